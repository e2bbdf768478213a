// Everything of flexarm's public C++ API in one include.
#pragma once

#include "flexarm/arm.hpp"
#include "flexarm/batch.hpp"
#include "flexarm/dynamics.hpp"
#include "flexarm/generalized_alpha.hpp"
#include "flexarm/integrators.hpp"
#include "flexarm/inverse_kinematics.hpp"
#include "flexarm/joint_trajectory.hpp"
#include "flexarm/kinematics.hpp"
#include "flexarm/linear_analysis.hpp"
#include "flexarm/link.hpp"
#include "flexarm/modes.hpp"
#include "flexarm/simulate.hpp"
#include "flexarm/torque_inputs.hpp"
#include "flexarm/tracking.hpp"
#include "flexarm/validation.hpp"
#include "flexarm/workspace.hpp"
