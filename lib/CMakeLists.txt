include(GNUInstallDirs)

add_library(nmpc
  src/common/status.cc
  src/control/error_state.cc
  src/control/gauss_newton_nmpc.cc
  src/control/hybrid_mpc.cc
  src/control/ocp_nmpc.cc
  src/control/tracking_residual.cc
  src/control/pd_id.cc
  src/gp/gaussian_process.cc
  src/gp/gp_file.cc
  src/gp/kernel_sums.cc
  src/model/autodiff_dynamics.cc
  src/model/integrator.cc
  src/model/pendulum.cc
  src/model/two_link_arm.cc
  src/sim/gp_training.cc
  src/sim/metrics.cc
  src/sim/paper_scenario.cc
)
add_library(nmpc::nmpc ALIAS nmpc)
# The GP kernel sums again for AVX2 + FMA, chosen at run time when the CPU
# has them (src/gp/kernel_sums.h). Off: the baseline build only.
option(NMPC_GP_AVX2 "Build the AVX2 variant of the GP kernel sums (x86-64)" ON)
if(NMPC_GP_AVX2 AND CMAKE_SYSTEM_PROCESSOR MATCHES "x86_64|AMD64|amd64"
   AND CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
  target_sources(nmpc PRIVATE src/gp/kernel_sums_avx2.cc)
  set_source_files_properties(src/gp/kernel_sums_avx2.cc PROPERTIES COMPILE_OPTIONS "-mavx2;-mfma")
  set_source_files_properties(src/gp/kernel_sums.cc PROPERTIES COMPILE_DEFINITIONS NMPC_HAVE_AVX2_KERNEL)
endif()
target_compile_features(nmpc PUBLIC cxx_std_17)
target_include_directories(nmpc
  PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
         $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>
  PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_link_libraries(nmpc PUBLIC Eigen3::Eigen Ceres::ceres)
set_target_properties(nmpc PROPERTIES POSITION_INDEPENDENT_CODE ON EXPORT_NAME nmpc)

# The Ipopt-based parts: their own target, so that the core needs only Eigen
# and Ceres. Ipopt's headers are private to it (lib/src/ipopt/).
if(NMPC_WITH_IPOPT)
  add_library(nmpc_ipopt src/ipopt/ipopt_nmpc.cc src/ipopt/ipopt_solver.cc src/ipopt/sparse_ipopt_solver.cc)
  add_library(nmpc::ipopt ALIAS nmpc_ipopt)
  target_include_directories(nmpc_ipopt PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
  target_link_libraries(nmpc_ipopt PUBLIC nmpc PRIVATE PkgConfig::IPOPT)
  set_target_properties(nmpc_ipopt PROPERTIES POSITION_INDEPENDENT_CODE ON EXPORT_NAME ipopt)
  set(_nmpc_targets nmpc nmpc_ipopt)
else()
  set(_nmpc_targets nmpc)
endif()
set(NMPC_CONFIG_WITH_IPOPT ${NMPC_WITH_IPOPT})

# Scenario files (YAML, nmpc/sim/scenario_file.h): their own target, so that
# only the programs that read them need yaml-cpp.
find_package(yaml-cpp QUIET)
nmpc_require(yaml-cpp_FOUND "yaml-cpp" libyaml-cpp-dev)
add_library(nmpc_scenario src/sim/scenario_file.cc)
add_library(nmpc::scenario ALIAS nmpc_scenario)
target_link_libraries(nmpc_scenario PUBLIC nmpc PRIVATE yaml-cpp)
if(NMPC_WITH_IPOPT)  # a file's Ipopt options are checked by Ipopt at load
  target_link_libraries(nmpc_scenario PRIVATE nmpc_ipopt)
  target_compile_definitions(nmpc_scenario PRIVATE NMPC_SCENARIO_CHECKS_IPOPT=1)
endif()
set_target_properties(nmpc_scenario PROPERTIES POSITION_INDEPENDENT_CODE ON EXPORT_NAME scenario)
list(APPEND _nmpc_targets nmpc_scenario)

include(CMakePackageConfigHelpers)
install(TARGETS ${_nmpc_targets} EXPORT nmpcTargets
  ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
  LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(DIRECTORY include/nmpc DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(EXPORT nmpcTargets NAMESPACE nmpc::
  DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/nmpc)
configure_package_config_file(${PROJECT_SOURCE_DIR}/cmake/nmpcConfig.cmake.in
  ${CMAKE_CURRENT_BINARY_DIR}/nmpcConfig.cmake
  INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/nmpc)
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/nmpcConfigVersion.cmake
  COMPATIBILITY SameMinorVersion)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/nmpcConfig.cmake
              ${CMAKE_CURRENT_BINARY_DIR}/nmpcConfigVersion.cmake
  DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/nmpc)
