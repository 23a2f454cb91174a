include(GNUInstallDirs)

add_library(nmpc
  src/common/status.cc
  src/control/box_qp.cc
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
  src/model/serial_chain.cc
  src/model/two_link_arm.cc
  src/ocp/riccati_qp.cc
  src/ocp/dense_condensing.cc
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
endif()
set(NMPC_CONFIG_WITH_IPOPT ${NMPC_WITH_IPOPT})
set(NMPC_CONFIG_WITH_SCENARIO ${NMPC_WITH_SCENARIO})

# Scenario files (YAML, nmpc/sim/scenario_file.h): their own target, so that
# only the programs that read them need yaml-cpp.
if(NMPC_WITH_SCENARIO)
add_library(nmpc_scenario src/sim/scenario_file.cc)
add_library(nmpc::scenario ALIAS nmpc_scenario)
target_link_libraries(nmpc_scenario PUBLIC nmpc PRIVATE yaml-cpp)
if(NMPC_WITH_IPOPT)  # a file's Ipopt options are checked by Ipopt at load
  target_link_libraries(nmpc_scenario PRIVATE nmpc_ipopt)
  target_compile_definitions(nmpc_scenario PRIVATE NMPC_SCENARIO_CHECKS_IPOPT=1)
endif()
set_target_properties(nmpc_scenario PROPERTIES POSITION_INDEPENDENT_CODE ON EXPORT_NAME scenario)
endif()

# URDF files (nmpc/urdf/urdf_chain.h): their own target, so that the core
# builds and installs without urdfdom. The recursions are in the core.
if(NMPC_WITH_URDF)
  add_library(nmpc_urdf src/urdf/urdf_chain.cc)
  add_library(nmpc::urdf ALIAS nmpc_urdf)
  target_link_libraries(nmpc_urdf PUBLIC nmpc PRIVATE urdfdom::urdfdom_model)
  set_target_properties(nmpc_urdf PROPERTIES POSITION_INDEPENDENT_CODE ON EXPORT_NAME urdf)
  # The shipped robots, for users of the installed toolkit: <prefix>/share/nmpc/urdf.
  install(DIRECTORY ${PROJECT_SOURCE_DIR}/urdf/ DESTINATION ${CMAKE_INSTALL_DATADIR}/nmpc/urdf
          FILES_MATCHING PATTERN "*.urdf")
endif()
set(NMPC_CONFIG_WITH_URDF ${NMPC_WITH_URDF})

# One export set per find_package component: the core (nmpcTargets), ipopt
# (nmpcIpoptTargets), scenario (nmpcScenarioTargets) and urdf (nmpcUrdfTargets), so that a user of
# the core alone needs neither Ipopt nor yaml-cpp.
include(CMakePackageConfigHelpers)
set(_nmpc_cmake_dir ${CMAKE_INSTALL_LIBDIR}/cmake/nmpc)
foreach(_part nmpc:nmpcTargets nmpc_ipopt:nmpcIpoptTargets nmpc_scenario:nmpcScenarioTargets
              nmpc_urdf:nmpcUrdfTargets)
  string(REPLACE ":" ";" _part ${_part})
  list(GET _part 0 _target)
  list(GET _part 1 _export)
  if(TARGET ${_target})
    install(TARGETS ${_target} EXPORT ${_export}
      ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
      LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
    install(EXPORT ${_export} NAMESPACE nmpc:: DESTINATION ${_nmpc_cmake_dir})
  endif()
endforeach()
# The headers of a target that is not built are not installed (the Ipopt
# options stay while nmpc::scenario, which reads them, is built).
set(_nmpc_skip_headers)
if(NOT NMPC_WITH_IPOPT AND NOT NMPC_WITH_SCENARIO)  # scenario_file.h uses IpoptOptions
  list(APPEND _nmpc_skip_headers PATTERN "ipopt" EXCLUDE)
endif()
if(NOT NMPC_WITH_SCENARIO)
  list(APPEND _nmpc_skip_headers PATTERN "scenario_file.h" EXCLUDE)
endif()
if(NOT NMPC_WITH_URDF)
  list(APPEND _nmpc_skip_headers PATTERN "urdf" EXCLUDE)
endif()
install(DIRECTORY include/nmpc DESTINATION ${CMAKE_INSTALL_INCLUDEDIR} ${_nmpc_skip_headers})
configure_package_config_file(${PROJECT_SOURCE_DIR}/cmake/nmpcConfig.cmake.in
  ${CMAKE_CURRENT_BINARY_DIR}/nmpcConfig.cmake
  INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/nmpc)
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/nmpcConfigVersion.cmake
  COMPATIBILITY SameMinorVersion)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/nmpcConfig.cmake
              ${CMAKE_CURRENT_BINARY_DIR}/nmpcConfigVersion.cmake
  DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/nmpc)
