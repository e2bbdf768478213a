// Batches of independent simulations on a thread pool.
//
// Each worker thread takes the next case from an atomic counter and runs it
// with a Workspace of its own (one per worker and arm: workspaces are the only
// mutable state of an evaluation, so the cases never share writable memory).
// A case's result depends only on the case: which worker ran it, and in what
// order, does not change a single bit (the workspace is scratch that every
// evaluation overwrites before reading).
//
// A case that throws does not stop the batch: its exception message is kept
// as that case's error, and the other cases still run. Only cancellation (the
// poll hook of BatchOptions throwing, e.g. on Ctrl-C) stops the batch early;
// run_cases() then rethrows that exception.
#pragma once

#include <atomic>
#include <chrono>
#include <cstddef>
#include <functional>
#include <stdexcept>
#include <string>
#include <vector>

#include "flexarm/arm.hpp"
#include "flexarm/simulate.hpp"
#include "flexarm/torque_inputs.hpp"

namespace flexarm {

struct BatchOptions {
  // Worker threads; 0 means std::thread::hardware_concurrency() (at least 1).
  // Never more workers than cases.
  int threads = 0;
  // Called on the calling thread about every poll_period while the workers
  // run (e.g. to let Python see Ctrl-C); throwing cancels the batch.
  std::function<void()> poll;
  std::chrono::milliseconds poll_period{50};
};

// Thrown inside a running case when the batch has been cancelled.
class BatchCancelled : public std::runtime_error {
 public:
  BatchCancelled() : std::runtime_error("the batch was cancelled") {}
};

// Number of workers for `requested` threads (0: hardware concurrency) and
// `cases` cases: at least 1, at most max(cases, 1). Throws
// std::invalid_argument naming `threads` when requested < 0.
int batch_threads(int requested, std::size_t cases);

// The generic pool. Runs job(index, worker, cancelled) for every index in
// [0, count) on batch_threads(options.threads, count) workers (worker in
// [0, workers)); a job should poll `cancelled` in long loops and stop with
// BatchCancelled. Returns one error message per case ("" for success):
// the what() of the exception the case threw. If options.poll throws, the
// remaining cases are skipped, running ones are asked to stop, and that
// exception is rethrown once every worker has finished.
using CaseJob = std::function<void(std::size_t index, int worker, const std::atomic<bool>& cancelled)>;
std::vector<std::string> run_cases(std::size_t count, const CaseJob& job, const BatchOptions& options = {});

// One simulation of a batch. `arm` is not owned: it must outlive the call.
struct BatchCase {
  const Arm* arm = nullptr;
  JointTorques torques{std::vector<TorqueInput>{}};
  SimulationOptions options;
};

// Result of one case: the trajectory, or the error that stopped it (the
// message of simulate()'s std::invalid_argument / std::domain_error).
struct BatchResult {
  Trajectory trajectory;  // empty when failed
  std::string error;      // "" on success
  bool ok() const { return error.empty(); }
};

// simulate(*c.arm, ws, c.torques, c.options) for every case, in parallel.
// results[k] belongs to cases[k] and is bit-identical to running that case
// alone. Torques given as a Python-style function (JointTorques::is_function)
// are refused with std::invalid_argument naming `cases[k].torques` before
// anything runs: a function may not be thread-safe, and calling back into an
// interpreter would serialise the pool.
std::vector<BatchResult> simulate_batch(const std::vector<BatchCase>& cases, const BatchOptions& options = {});

}  // namespace flexarm
