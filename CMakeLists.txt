cmake_minimum_required(VERSION 3.16)
project(nmpc VERSION 0.1.0 LANGUAGES CXX)

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

# NMPC_LIBRARY_ONLY: the libraries alone (no tests, benchmarks, programs or
# examples), which need only Eigen and Ceres, plus Ipopt and yaml-cpp for
# nmpc::ipopt and nmpc::scenario when those are found.
option(NMPC_LIBRARY_ONLY "Build and install the libraries only" OFF)
set(_nmpc_parts ON)
if(NMPC_LIBRARY_ONLY)
  set(_nmpc_parts OFF)
endif()
option(NMPC_BUILD_TESTS "Build the GoogleTest suite" ${_nmpc_parts})
option(NMPC_BUILD_BENCHMARKS "Build the Catch2 benchmarks" ${_nmpc_parts})
option(NMPC_BUILD_APPS "Build the programs in apps/" ${_nmpc_parts})
option(NMPC_BUILD_EXAMPLES "Build the examples in examples/ (run as tests)" ${_nmpc_parts})
option(NMPC_SANITIZE "Build everything with AddressSanitizer and UBSan" OFF)
option(NMPC_BUILD_FUZZERS "Build the libFuzzer targets of tests/fuzz (needs clang++)" OFF)

# Each dependency is a Debian 12 package; say which one when it is missing.
function(nmpc_require found what package)
  if(NOT ${found})
    message(FATAL_ERROR "${what} not found: install the Debian package "
                        "'${package}' (or run scripts/setup.sh)")
  endif()
endfunction()

find_package(Eigen3 3.3 QUIET NO_MODULE)
nmpc_require(Eigen3_FOUND "Eigen3" libeigen3-dev)
find_package(Ceres QUIET)
nmpc_require(Ceres_FOUND "Ceres Solver" libceres-dev)

find_package(PkgConfig QUIET)
if(PkgConfig_FOUND)
  pkg_check_modules(IPOPT QUIET IMPORTED_TARGET ipopt)
endif()
# On when pkg-config found Ipopt (an unset IPOPT_FOUND gives OFF).
option(NMPC_WITH_IPOPT "Build the Ipopt-based target nmpc::ipopt" ${IPOPT_FOUND})
if(NMPC_WITH_IPOPT)
  nmpc_require(IPOPT_FOUND "Ipopt (pkg-config 'ipopt')" coinor-libipopt-dev)
endif()

find_package(yaml-cpp QUIET)
option(NMPC_WITH_SCENARIO "Build the scenario-file target nmpc::scenario (yaml-cpp)"
       ${yaml-cpp_FOUND})
if(NMPC_WITH_SCENARIO OR NMPC_BUILD_APPS OR NMPC_BUILD_TESTS OR NMPC_BUILD_FUZZERS)
  nmpc_require(yaml-cpp_FOUND "yaml-cpp" libyaml-cpp-dev)
  set(NMPC_WITH_SCENARIO ON)
endif()

find_package(urdfdom QUIET)
option(NMPC_WITH_URDF "Build the URDF reader nmpc::urdf (liburdfdom-dev)" ${urdfdom_FOUND})
if(NMPC_WITH_URDF OR NMPC_BUILD_APPS OR NMPC_BUILD_TESTS OR NMPC_BUILD_BENCHMARKS
   OR NMPC_BUILD_FUZZERS)
  nmpc_require(urdfdom_FOUND "urdfdom" liburdfdom-dev)
  set(NMPC_WITH_URDF ON)
endif()

if(NMPC_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer
                      -fno-sanitize-recover=all)
  add_link_options(-fsanitize=address,undefined)
endif()

if(NMPC_BUILD_FUZZERS)
  if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
    message(FATAL_ERROR "NMPC_BUILD_FUZZERS needs clang++ (CXX=clang++; Debian packages "
                        "clang and libclang-rt-14-dev): scripts/fuzz.sh sets it up")
  endif()
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-omit-frame-pointer
                      -fno-sanitize-recover=all)
  add_link_options(-fsanitize=address,undefined)
endif()

add_subdirectory(lib)

if(NMPC_BUILD_APPS OR NMPC_BUILD_FUZZERS)
  find_package(CLI11 QUIET CONFIG)
  if(NOT CLI11_FOUND)
    find_path(CLI11_INCLUDE_DIR CLI/CLI.hpp)
    nmpc_require(CLI11_INCLUDE_DIR "CLI11" libcli11-dev)
    add_library(CLI11::CLI11 INTERFACE IMPORTED)
    target_include_directories(CLI11::CLI11 INTERFACE ${CLI11_INCLUDE_DIR})
  endif()
endif()
if(NMPC_BUILD_APPS)
  add_subdirectory(apps)
endif()
if(NMPC_BUILD_FUZZERS)
  add_subdirectory(tests/fuzz)
endif()

if(NMPC_BUILD_TESTS OR NMPC_BUILD_BENCHMARKS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(NMPC_BUILD_EXAMPLES)
  enable_testing()
  add_subdirectory(examples)
endif()
