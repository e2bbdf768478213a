cmake_minimum_required(VERSION 3.18)
# The version is written once, in the file VERSION (pyproject.toml reads it too).
file(STRINGS "${CMAKE_CURRENT_SOURCE_DIR}/VERSION" FLEXARM_VERSION LIMIT_COUNT 1)
project(flexarm VERSION ${FLEXARM_VERSION} LANGUAGES CXX)

# ---------------------------------------------------------------------------
# Options. Inside a scikit-build-core build SKBUILD is "2", which option()
# would read as OFF, so the Python module is decided with if(DEFINED SKBUILD).
# ---------------------------------------------------------------------------
option(FLEXARM_BUILD_TESTS "Build the C++ unit tests (needs GoogleTest)" OFF)
option(FLEXARM_BUILD_BENCH "Build the C++ benchmark executable (needs Google Benchmark)" OFF)
option(FLEXARM_BUILD_PYTHON "Build the Python extension outside a pip build (development)" OFF)
option(FLEXARM_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
include(GNUInstallDirs)  # before any use of CMAKE_INSTALL_*DIR
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_CXX_FLAGS_RELEASE "-O3 -DNDEBUG")

if(FLEXARM_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=all)
  add_link_options(-fsanitize=address,undefined)
endif()

# Eigen: Debian's libeigen3-dev, or cmeel-eigen from PyPI. cmeel installs its
# config under <prefix>/cmeel.prefix, which CMake's config search does not
# enter by itself.
foreach(_prefix IN LISTS CMAKE_PREFIX_PATH)
  if(EXISTS "${_prefix}/cmeel.prefix")
    list(APPEND CMAKE_PREFIX_PATH "${_prefix}/cmeel.prefix")
  endif()
endforeach()
if(DEFINED SKBUILD OR FLEXARM_BUILD_PYTHON)
  find_package(Python 3.11 COMPONENTS Interpreter Development.Module REQUIRED)
  execute_process(
    COMMAND "${Python_EXECUTABLE}" -c "import sysconfig; print(sysconfig.get_paths()['purelib'])"
    OUTPUT_VARIABLE _purelib OUTPUT_STRIP_TRAILING_WHITESPACE)
  if(EXISTS "${_purelib}/cmeel.prefix")
    list(APPEND CMAKE_PREFIX_PATH "${_purelib}/cmeel.prefix")
  endif()
  execute_process(
    COMMAND "${Python_EXECUTABLE}" -c "import pybind11; print(pybind11.get_cmake_dir())"
    OUTPUT_VARIABLE _pybind11_dir OUTPUT_STRIP_TRAILING_WHITESPACE ERROR_QUIET)
  if(_pybind11_dir)
    list(APPEND CMAKE_PREFIX_PATH "${_pybind11_dir}")
  endif()
endif()
find_package(Eigen3 3.3 CONFIG REQUIRED)
find_package(Threads REQUIRED)

# ---------------------------------------------------------------------------
# The C++ library: flexarm::flexarm
# ---------------------------------------------------------------------------
file(GLOB FLEXARM_SOURCES CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/cpp/src/*.cpp")
add_library(flexarm STATIC ${FLEXARM_SOURCES})
add_library(flexarm::flexarm ALIAS flexarm)
set_target_properties(flexarm PROPERTIES POSITION_INDEPENDENT_CODE ON EXPORT_NAME flexarm)
target_include_directories(flexarm PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/cpp/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(flexarm PUBLIC Eigen3::Eigen Threads::Threads)
target_compile_features(flexarm PUBLIC cxx_std_17)
target_compile_options(flexarm PRIVATE -Wall -Wextra -Wpedantic)

include(CMakePackageConfigHelpers)
install(TARGETS flexarm EXPORT flexarmTargets
  ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR} COMPONENT dev
  LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR} COMPONENT dev)
# validation.hpp is the library's own input checking, not part of the API: not installed.
install(DIRECTORY cpp/include/flexarm DESTINATION ${CMAKE_INSTALL_INCLUDEDIR} COMPONENT dev
        PATTERN "validation.hpp" EXCLUDE)
install(EXPORT flexarmTargets NAMESPACE flexarm::
  DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/flexarm COMPONENT dev)
configure_package_config_file(cmake/flexarmConfig.cmake.in
  "${CMAKE_CURRENT_BINARY_DIR}/flexarmConfig.cmake"
  INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/flexarm)
write_basic_package_version_file("${CMAKE_CURRENT_BINARY_DIR}/flexarmConfigVersion.cmake"
  COMPATIBILITY SameMajorVersion)
install(FILES "${CMAKE_CURRENT_BINARY_DIR}/flexarmConfig.cmake"
  "${CMAKE_CURRENT_BINARY_DIR}/flexarmConfigVersion.cmake"
  DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/flexarm COMPONENT dev)

# ---------------------------------------------------------------------------
# Python extension flexarm._core (pip build, or development build)
# ---------------------------------------------------------------------------
if(DEFINED SKBUILD OR FLEXARM_BUILD_PYTHON)
  find_package(pybind11 CONFIG REQUIRED)
  file(GLOB FLEXARM_BINDINGS CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/cpp/bindings/*.cpp")
  pybind11_add_module(_core ${FLEXARM_BINDINGS})
  # flexarm.__version__ comes from the extension (one definition: VERSION).
  set_source_files_properties(cpp/bindings/module.cpp PROPERTIES COMPILE_DEFINITIONS
                              "FLEXARM_VERSION=\"${PROJECT_VERSION}\"")
  target_link_libraries(_core PRIVATE flexarm::flexarm)
  install(TARGETS _core LIBRARY DESTINATION flexarm COMPONENT python)
  # The theory document travels with the package (reports link their sections to it).
  install(FILES docs/theory.md DESTINATION flexarm COMPONENT python)
  if(NOT DEFINED SKBUILD)
    # Development layout: <build>/python/flexarm holds a copy of the package
    # and the extension, so PYTHONPATH=<build>/python imports it.
    set_target_properties(_core PROPERTIES LIBRARY_OUTPUT_DIRECTORY "${CMAKE_BINARY_DIR}/python/flexarm")
    add_custom_target(flexarm_python_sources ALL
      COMMAND ${CMAKE_COMMAND} -E copy_directory
              "${CMAKE_CURRENT_SOURCE_DIR}/python/flexarm" "${CMAKE_BINARY_DIR}/python/flexarm"
      COMMAND ${CMAKE_COMMAND} -E copy
              "${CMAKE_CURRENT_SOURCE_DIR}/docs/theory.md" "${CMAKE_BINARY_DIR}/python/flexarm/theory.md")
    add_dependencies(_core flexarm_python_sources)
  endif()
endif()

if(FLEXARM_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests/cpp)
endif()
if(FLEXARM_BUILD_BENCH)
  add_subdirectory(bench)
endif()
