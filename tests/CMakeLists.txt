find_package(GTest QUIET)
nmpc_require(GTest_FOUND "GoogleTest" libgtest-dev)
include(GoogleTest)

# The unit tests: one file per library file, all in one executable to keep
# link time down on 2 cores. Tests that replace global operator new live in
# their own executables.
add_executable(nmpc_tests
  check/jacobian_check_test.cc
  check/ocp_jacobian_check_test.cc
  control/box_qp_test.cc
  control/gauss_newton_nmpc_test.cc
  control/hybrid_mpc_test.cc
  control/hybrid_mpc_transform_test.cc
  control/ocp_nmpc_test.cc
  control/predictive_cost_reference_test.cc
  control/fault_injection_test.cc
  control/pd_id_test.cc
  control/tracking_residual_test.cc
  gp/gaussian_process_test.cc
  gp/kernel_sums_test.cc
  model/autodiff_dynamics_test.cc
  model/integrator_test.cc
  model/manipulator_test.cc
  model/pendulum_test.cc
  model/serial_chain_test.cc
  model/two_link_arm_test.cc
  ocp/riccati_qp_test.cc
  ocp/sqp_solver_test.cc
  sim/closed_loop_test.cc
  sim/gp_training_test.cc
  sim/metrics_test.cc
  sim/paper_scenario_test.cc
  sim/scenario_file_test.cc
)
target_link_libraries(nmpc_tests PRIVATE nmpc::nmpc nmpc::scenario GTest::gtest_main)
target_compile_definitions(nmpc_tests PRIVATE NMPC_SCENARIO_DIR="${PROJECT_SOURCE_DIR}/scenarios")
if(NMPC_WITH_IPOPT)  # nmpc::scenario then checks a file's Ipopt options
  target_compile_definitions(nmpc_tests PRIVATE NMPC_HAVE_IPOPT)
endif()
# tests/ for the shared test helpers, lib/src for the library's private parts.
target_include_directories(nmpc_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}
                                              ${PROJECT_SOURCE_DIR}/lib/src)
# A cache of trained GPs shared by the test processes of one ctest run.
set(NMPC_TEST_CACHE_DIR ${CMAKE_CURRENT_BINARY_DIR}/test_cache)
target_compile_definitions(nmpc_tests PRIVATE NMPC_TEST_CACHE_DIR="${NMPC_TEST_CACHE_DIR}")
add_test(NAME test_cache.clear
         COMMAND ${CMAKE_COMMAND} -E rm -rf ${NMPC_TEST_CACHE_DIR})
add_test(NAME test_cache.create
         COMMAND ${CMAKE_COMMAND} -E make_directory ${NMPC_TEST_CACHE_DIR})
set_tests_properties(test_cache.clear PROPERTIES FIXTURES_SETUP test_cache_clear)
set_tests_properties(test_cache.create PROPERTIES FIXTURES_SETUP test_cache
                     FIXTURES_REQUIRED test_cache_clear)
gtest_discover_tests(nmpc_tests DISCOVERY_MODE PRE_TEST
                     PROPERTIES FIXTURES_REQUIRED test_cache)

# A problem that does not fit the ocp layer stops the compiler at a
# static_assert naming what is missing (ocp/problem.h), and that error comes
# first; case 0, the well-formed problem, and case 6, double-only functors
# with their Jacobians (no Jets needed), compile.
set(bad_problem_messages
    "compiles"
    "declares static constexpr int kNx, kNu and kNr"
    "Dynamics must accept ceres::Jet for x, u and x_next"
    "kNh > 0 needs: template <typename T> bool PathConstraint"
    "an OCP problem needs: template <typename T> bool Residual"
    "kNrN > 0 needs: template <typename T> bool TerminalResidual"
    "compiles")
set(bad_problem_case 0)
foreach(message IN LISTS bad_problem_messages)
  add_test(NAME compile_fail.bad_problem_${bad_problem_case}
           COMMAND ${CMAKE_COMMAND} -DCXX=${CMAKE_CXX_COMPILER}
                   "-DINCLUDES=${PROJECT_SOURCE_DIR}/lib/include;$<TARGET_PROPERTY:Eigen3::Eigen,INTERFACE_INCLUDE_DIRECTORIES>;$<TARGET_PROPERTY:Ceres::ceres,INTERFACE_INCLUDE_DIRECTORIES>"
                   -DSOURCE=${CMAKE_CURRENT_SOURCE_DIR}/compile_fail/bad_problems.cc
                   -DCASE=${bad_problem_case} "-DMESSAGE=${message}"
                   -P ${CMAKE_CURRENT_SOURCE_DIR}/compile_fail/expect_compile_error.cmake)
  math(EXPR bad_problem_case "${bad_problem_case} + 1")
endforeach()

if(NMPC_WITH_IPOPT)
  add_executable(nmpc_ipopt_tests ipopt/ipopt_nmpc_test.cc ipopt/constraint_example_test.cc ipopt/ocp_ipopt_test.cc
                 ipopt/ocp_closed_loop_test.cc
                 ipopt/ocp_ipopt_nmpc_test.cc
                 ipopt/stage_constraint_jacobian_test.cc)
  target_link_libraries(nmpc_ipopt_tests PRIVATE nmpc::ipopt GTest::gtest_main)
  target_include_directories(nmpc_ipopt_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  gtest_discover_tests(nmpc_ipopt_tests DISCOVERY_MODE PRE_TEST)
  add_test(NAME readme.constraint_example
           COMMAND ${CMAKE_COMMAND} -DREADME=${PROJECT_SOURCE_DIR}/docs/ipopt.md
                   -DSOURCE=${CMAKE_CURRENT_SOURCE_DIR}/ipopt/constraint_example_test.cc
                   -P ${CMAKE_CURRENT_SOURCE_DIR}/apps/readme_example.cmake)
endif()

# URDF files (nmpc::urdf): the shipped robots and the files the reader refuses.
add_executable(nmpc_urdf_tests urdf/urdf_chain_test.cc urdf/urdf_controllers_test.cc)
target_link_libraries(nmpc_urdf_tests PRIVATE nmpc::urdf GTest::gtest_main)
target_compile_definitions(nmpc_urdf_tests PRIVATE NMPC_URDF_DIR="${PROJECT_SOURCE_DIR}/urdf")
gtest_discover_tests(nmpc_urdf_tests DISCOVERY_MODE PRE_TEST)

add_executable(nmpc_no_allocation_test control/no_allocation_test.cc)
target_link_libraries(nmpc_no_allocation_test PRIVATE nmpc::nmpc GTest::gtest_main)
target_include_directories(nmpc_no_allocation_test PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
if(NMPC_WITH_IPOPT)  # to measure where Ipopt allocates
  target_link_libraries(nmpc_no_allocation_test PRIVATE nmpc::ipopt)
  target_compile_definitions(nmpc_no_allocation_test PRIVATE NMPC_HAVE_IPOPT)
endif()
gtest_discover_tests(nmpc_no_allocation_test DISCOVERY_MODE PRE_TEST)

# The Jacobian checker, as a user runs it: passes at the default tolerance,
# fails (non-zero) at an absurd one, and rejects a bad flag with status 2.
if(NMPC_BUILD_APPS)
  add_test(NAME app.check_jacobians.passes COMMAND nmpc_check_jacobians --samples 50)
  add_test(NAME app.check_jacobians.fails_at_tiny_tol
           COMMAND nmpc_check_jacobians --samples 5 --tol 1e-15)
  set_tests_properties(app.check_jacobians.fails_at_tiny_tol PROPERTIES WILL_FAIL TRUE)
  add_test(NAME app.check_jacobians.json
           COMMAND ${CMAKE_COMMAND} -DEXE=$<TARGET_FILE:nmpc_check_jacobians>
                   -DOUT=${CMAKE_CURRENT_BINARY_DIR}/jacobians.json
                   -P ${CMAKE_CURRENT_SOURCE_DIR}/apps/check_jacobians_json.cmake)
  # A user's robot: the shipped URDF files pass; a bad file or tip is status 2, named.
  add_test(NAME app.check_jacobians.urdf_panda
           COMMAND nmpc_check_jacobians --urdf ${PROJECT_SOURCE_DIR}/urdf/panda.urdf
                   --tip panda_link8 --samples 50)
  add_test(NAME app.check_jacobians.urdf_two_link
           COMMAND nmpc_check_jacobians --urdf ${PROJECT_SOURCE_DIR}/urdf/two_link_arm.urdf
                   --tip tip --samples 50)
  add_test(NAME app.check_jacobians.urdf_bad_tip
           COMMAND ${CMAKE_COMMAND} -DEXE=$<TARGET_FILE:nmpc_check_jacobians>
                   "-DARGS=--urdf;${PROJECT_SOURCE_DIR}/urdf/panda.urdf;--tip;hand"
                   -DSTATUS=2 "-DMESSAGE=panda.urdf: there is no link 'hand' (the tip)"
                   -P ${CMAKE_CURRENT_SOURCE_DIR}/apps/expect_status.cmake)
  add_test(NAME app.check_jacobians.urdf_no_tip
           COMMAND ${CMAKE_COMMAND} -DEXE=$<TARGET_FILE:nmpc_check_jacobians>
                   "-DARGS=--urdf;${PROJECT_SOURCE_DIR}/urdf/panda.urdf"
                   -DSTATUS=2 "-DMESSAGE=--urdf needs --tip LINK"
                   -P ${CMAKE_CURRENT_SOURCE_DIR}/apps/expect_status.cmake)
  add_test(NAME app.check_jacobians.urdf_not_a_urdf
           COMMAND ${CMAKE_COMMAND} -DEXE=$<TARGET_FILE:nmpc_check_jacobians>
                   "-DARGS=--urdf;${CMAKE_CURRENT_SOURCE_DIR}/apps/bad_scenario.yaml;--tip;x"
                   -DSTATUS=2 "-DMESSAGE=bad_scenario.yaml: not a valid URDF"
                   -P ${CMAKE_CURRENT_SOURCE_DIR}/apps/expect_status.cmake)
  foreach(bad "--tol;-1" "--tol;abc" "--tol;nan" "--samples;0" "--no-such-flag" "--tip;x")
    string(REPLACE ";" "_" name "${bad}")
    add_test(NAME app.check_jacobians.bad_flag${name}
             COMMAND ${CMAKE_COMMAND} -DEXE=$<TARGET_FILE:nmpc_check_jacobians>
                     "-DARGS=${bad}" -DSTATUS=2
                     -P ${CMAKE_CURRENT_SOURCE_DIR}/apps/expect_status.cmake)
  endforeach()
  add_test(NAME app.compare.summary
           COMMAND ${CMAKE_COMMAND} -DEXE=$<TARGET_FILE:nmpc_compare>
                   -DOUT=${CMAKE_CURRENT_BINARY_DIR}/compare_out
                   -P ${CMAKE_CURRENT_SOURCE_DIR}/apps/compare_summary.cmake)
  add_test(NAME app.compare.deterministic
           COMMAND ${CMAKE_COMMAND} -DEXE=$<TARGET_FILE:nmpc_compare>
                   -DOUT=${CMAKE_CURRENT_BINARY_DIR}/determinism
                   -P ${CMAKE_CURRENT_SOURCE_DIR}/apps/determinism.cmake)
  add_test(NAME app.compare.gp_models
           COMMAND ${CMAKE_COMMAND} -DEXE=$<TARGET_FILE:nmpc_compare>
                   -DOUT=${CMAKE_CURRENT_BINARY_DIR}/compare_gp_out
                   -P ${CMAKE_CURRENT_SOURCE_DIR}/apps/compare_gp.cmake)
  set(sweep_controllers pd_id,nmpc,gp_id,gp_mpc_sparse)
  if(NMPC_WITH_IPOPT)
    string(APPEND sweep_controllers ",ipopt_nmpc")  # MUMPS from two threads
  endif()
  add_test(NAME app.compare.sweep
           COMMAND ${CMAKE_COMMAND} -DEXE=$<TARGET_FILE:nmpc_compare>
                   -DOUT=${CMAKE_CURRENT_BINARY_DIR}/sweep
                   "-DSCENARIOS=${CMAKE_CURRENT_SOURCE_DIR}/apps/sweep_scenario.yaml,${CMAKE_CURRENT_SOURCE_DIR}/apps/sweep_scenario_limited.yaml"
                   "-DCONTROLLERS=${sweep_controllers}"
                   -P ${CMAKE_CURRENT_SOURCE_DIR}/apps/sweep.cmake)
  if(NMPC_WITH_IPOPT)
    # ipopt_nmpc's classes and transcriptions in nmpc_compare; the whole 10 s (the
    # pinned figures) without the sanitizers, 1 s with them.
    if(NMPC_SANITIZE)
      set(transcription_args -DDURATION=1 -DPINNED=OFF)
    else()
      set(transcription_args -DDURATION=10 -DPINNED=ON)
    endif()
    add_test(NAME app.compare.ipopt_transcriptions
             COMMAND ${CMAKE_COMMAND} -DEXE=$<TARGET_FILE:nmpc_compare>
                     -DOUT=${CMAKE_CURRENT_BINARY_DIR}/ipopt_transcriptions ${transcription_args}
                     "-DSCENARIOS=${CMAKE_CURRENT_SOURCE_DIR}/apps/ipopt_multiple_shooting.yaml,${CMAKE_CURRENT_SOURCE_DIR}/apps/ipopt_multiple_shooting_limited.yaml,${CMAKE_CURRENT_SOURCE_DIR}/apps/ipopt_ocp_condensed.yaml,${CMAKE_CURRENT_SOURCE_DIR}/apps/ipopt_ocp_condensed_limited.yaml,${CMAKE_CURRENT_SOURCE_DIR}/apps/ipopt_condensed.yaml,${CMAKE_CURRENT_SOURCE_DIR}/apps/ipopt_condensed_limited.yaml"
                     -P ${CMAKE_CURRENT_SOURCE_DIR}/apps/ipopt_transcriptions.cmake)
  endif()
  # The RMSE in README.md, docs/comparison.md and docs/torque_limits.md
  # against one default run of nmpc_compare (40 s in Release; not run with
  # the sanitizers, where the 78 runs take several minutes).
  if(NOT NMPC_SANITIZE)
    add_test(NAME docs.results_tables
             COMMAND ${CMAKE_COMMAND} -DEXE=$<TARGET_FILE:nmpc_compare>
                     -DOUT=${CMAKE_CURRENT_BINARY_DIR}/docs_tables -DDOCS=${PROJECT_SOURCE_DIR}
                     -P ${CMAKE_CURRENT_SOURCE_DIR}/apps/docs_tables.cmake)
  endif()
  add_test(NAME readme.scenario_example
           COMMAND ${CMAKE_COMMAND} -DEXE=$<TARGET_FILE:nmpc_compare>
                   -DREADME=${PROJECT_SOURCE_DIR}/docs/scenarios_and_sweeps.md
                   -DOUT=${CMAKE_CURRENT_BINARY_DIR}/readme_scenario
                   -P ${CMAKE_CURRENT_SOURCE_DIR}/apps/readme_scenario.cmake)
  # A URDF robot's scenarios (needs nmpc::urdf): the shipped Panda file, and
  # one whose torque limits bind, with every controller.
  if(NMPC_WITH_URDF)
    set(panda_controllers pd_id,mpc,nmpc,nmpc_rti)
    set(panda_agree OFF)
    if(NMPC_WITH_IPOPT)
      string(APPEND panda_controllers ",ipopt_nmpc")
      set(panda_agree ON)
    endif()
    add_test(NAME app.compare.panda
             COMMAND ${CMAKE_COMMAND} -DEXE=$<TARGET_FILE:nmpc_compare>
                     -DOUT=${CMAKE_CURRENT_BINARY_DIR}/compare_panda -DSCENARIO=panda
                     -DDURATION=2 "-DCONTROLLERS=${panda_controllers}"
                     "-DLIMITS=87;87;87;87;12;12;12" -DAGREE=${panda_agree}
                     -P ${CMAKE_CURRENT_SOURCE_DIR}/apps/compare_panda.cmake)
    # Every controller of nmpc_compare (nmpc::apps::ControllerNames()).
    set(all_controllers "pd_id,mpc,nmpc,gp_id,gp_mpc,gp_nmpc,gp_id_sparse,gp_mpc_sparse,gp_nmpc_sparse,nmpc_rti,gp_nmpc_rti")
    if(NMPC_WITH_IPOPT)
      string(APPEND all_controllers ",ipopt_nmpc,gp_ipopt_nmpc")
    endif()
    # Each of these reaches one of its limits at least once there (gp_id and
    # gp_id_sparse, whose learned inverse dynamics ask for less, do not).
    string(REPLACE "gp_id," "" reaching "${all_controllers}")
    string(REPLACE "gp_id_sparse," "" reaching "${reaching}")
    add_test(NAME app.compare.panda_limited
             COMMAND ${CMAKE_COMMAND} -DEXE=$<TARGET_FILE:nmpc_compare>
                     -DOUT=${CMAKE_CURRENT_BINARY_DIR}/compare_panda_limited
                     -DSCENARIO=${CMAKE_CURRENT_SOURCE_DIR}/apps/panda_limited.yaml
                     -DDURATION=1 "-DCONTROLLERS=${all_controllers}"
                     "-DLIMITS=20;30;20;25;5;5;5" "-DREACHING=${reaching}" -DAGREE=${panda_agree}
                     -P ${CMAKE_CURRENT_SOURCE_DIR}/apps/compare_panda.cmake)
    # One run holds scenarios of one kind; sweeps draw the arm's parameters.
    add_test(NAME app.compare.panda_with_paper
             COMMAND ${CMAKE_COMMAND} -DEXE=$<TARGET_FILE:nmpc_compare>
                     "-DARGS=--scenario;paper,panda;--no-plots;--out;${CMAKE_CURRENT_BINARY_DIR}/mixed"
                     -DSTATUS=2 "-DMESSAGE=run them apart"
                     -P ${CMAKE_CURRENT_SOURCE_DIR}/apps/expect_status.cmake)
    add_test(NAME app.compare.panda_sweep
             COMMAND ${CMAKE_COMMAND} -DEXE=$<TARGET_FILE:nmpc_compare>
                     "-DARGS=--scenario;panda;--sweep;2;--no-plots;--out;${CMAKE_CURRENT_BINARY_DIR}/panda_sweep"
                     -DSTATUS=2 "-DMESSAGE=--sweep draws the two-link arm's parameters"
                     -P ${CMAKE_CURRENT_SOURCE_DIR}/apps/expect_status.cmake)
    add_test(NAME app.compare.panda_bad_urdf
             COMMAND ${CMAKE_COMMAND} -DEXE=$<TARGET_FILE:nmpc_compare>
                     "-DARGS=--scenario;${CMAKE_CURRENT_SOURCE_DIR}/apps/panda_bad_tip.yaml;--no-plots;--out;${CMAKE_CURRENT_BINARY_DIR}/panda_bad"
                     -DSTATUS=2 "-DMESSAGE=panda.urdf: there is no link 'hand' (the tip)"
                     -P ${CMAKE_CURRENT_SOURCE_DIR}/apps/expect_status.cmake)
  endif()
  # A scenario file with an error: exit 2, the file, line and key named.
  add_test(NAME app.compare.bad_scenario_file
           COMMAND ${CMAKE_COMMAND} -DEXE=$<TARGET_FILE:nmpc_compare>
                   "-DARGS=--scenario;${CMAKE_CURRENT_SOURCE_DIR}/apps/bad_scenario.yaml;--no-plots;--out;${CMAKE_CURRENT_BINARY_DIR}/bad_scenario"
                   -DSTATUS=2
                   "-DMESSAGE=bad_scenario.yaml:6:18: controllers.nmpc.horizon: 0 is out of range"
                   -P ${CMAKE_CURRENT_SOURCE_DIR}/apps/expect_status.cmake)
  # --duration over a file's tiny dt: too many steps, refused (not an int overflow).
  add_test(NAME app.compare.duration_overflow
           COMMAND ${CMAKE_COMMAND} -DEXE=$<TARGET_FILE:nmpc_compare>
                   "-DARGS=--scenario;${CMAKE_CURRENT_SOURCE_DIR}/apps/tiny_dt.yaml;--duration;3600;--no-plots;--out;${CMAKE_CURRENT_BINARY_DIR}/tiny_dt"
                   -DSTATUS=2 "-DMESSAGE=must hold 1 to 1e8 periods of dt"
                   -P ${CMAKE_CURRENT_SOURCE_DIR}/apps/expect_status.cmake)
  foreach(bad "--controllers;lqr" "--mismatch;-1" "--mismatch;x" "--duration;0"
              "--mismatch;nan" "--mismatch=0.1,nan" "--duration;nan"
              "--scenario;moon" "--scenario;/no/such.yaml" "--out;/proc/nope/x" "--bogus"
              "--shard;2/2" "--shard;1" "--shard;-1/2" "--sweep;-3" "--threads;x"
              "--shard;0/2" "--seed;3"
              "--mismatch;0.1,0.1")
    string(REGEX REPLACE "[;/=,]" "_" name "${bad}")
    add_test(NAME app.compare.bad_flag${name}
             COMMAND ${CMAKE_COMMAND} -DEXE=$<TARGET_FILE:nmpc_compare>
                     "-DARGS=${bad};--no-plots;--duration;0.05" -DSTATUS=2
                     -P ${CMAKE_CURRENT_SOURCE_DIR}/apps/expect_status.cmake)
  endforeach()
endif()

# find_package(nmpc) from a consumer project, against an install into a
# temporary prefix. Not in the sanitizer build (it checks packaging only).
if(NOT NMPC_SANITIZE)
  add_test(NAME install.find_package
           COMMAND ${CMAKE_COMMAND} -DBUILD_DIR=${PROJECT_BINARY_DIR}
                   -DSOURCE_DIR=${CMAKE_CURRENT_SOURCE_DIR}/install
                   -DWORK_DIR=${CMAKE_CURRENT_BINARY_DIR}/install_check
                   -DEXPECT_IPOPT=${NMPC_WITH_IPOPT} -DEXPECT_APPS=${NMPC_BUILD_APPS}
                   -DEXPECT_URDF=${NMPC_WITH_URDF}
                   -P ${CMAKE_CURRENT_SOURCE_DIR}/install/run_install_check.cmake)
endif()

if(NMPC_BUILD_BENCHMARKS)
  find_package(Catch2 2 QUIET)
  nmpc_require(Catch2_FOUND "Catch2 v2" catch2)
  add_executable(nmpc_bench bench/controllers_bench.cc)
  target_link_libraries(nmpc_bench PRIVATE nmpc::nmpc Catch2::Catch2)
  target_include_directories(nmpc_bench PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  if(NMPC_WITH_IPOPT)
    target_link_libraries(nmpc_bench PRIVATE nmpc::ipopt)
    target_compile_definitions(nmpc_bench PRIVATE NMPC_HAVE_IPOPT)
  endif()
  set_target_properties(nmpc_bench PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR}/bench)
  add_executable(nmpc_horizon_bench bench/horizon_bench.cc)
  target_link_libraries(nmpc_horizon_bench PRIVATE nmpc::nmpc)
  target_include_directories(nmpc_horizon_bench PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  set_target_properties(nmpc_horizon_bench PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR}/bench)
  add_executable(nmpc_joints_bench bench/joints_bench.cc)
  target_link_libraries(nmpc_joints_bench PRIVATE nmpc::nmpc nmpc::urdf)
  target_compile_definitions(nmpc_joints_bench PRIVATE NMPC_URDF_DIR="${PROJECT_SOURCE_DIR}/urdf")
  target_include_directories(nmpc_joints_bench PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  set_target_properties(nmpc_joints_bench PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR}/bench)
  # Not a benchmark: the probes behind docs/torque_limits.md's account of
  # constrained GP-MPC (it prints two tables).
  add_executable(nmpc_limits_probe bench/limits_probe.cc)
  target_link_libraries(nmpc_limits_probe PRIVATE nmpc::scenario)
  set_target_properties(nmpc_limits_probe PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR}/bench)
endif()
