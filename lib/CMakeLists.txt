include(GNUInstallDirs)

add_library(nmpc
  src/common/status.cc
  src/control/error_state.cc
  src/control/gauss_newton_nmpc.cc
  src/control/hybrid_mpc.cc
  src/control/pd_id.cc
  src/gp/gaussian_process.cc
  src/gp/gp_file.cc
  src/model/integrator.cc
  src/model/pendulum.cc
  src/model/two_link_arm.cc
  src/sim/gp_training.cc
  src/sim/metrics.cc
  src/sim/paper_scenario.cc
)
add_library(nmpc::nmpc ALIAS nmpc)
target_compile_features(nmpc PUBLIC cxx_std_17)
target_include_directories(nmpc
  PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
         $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>
  PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_link_libraries(nmpc PUBLIC Eigen3::Eigen Ceres::ceres)
set_target_properties(nmpc PROPERTIES POSITION_INDEPENDENT_CODE ON EXPORT_NAME nmpc)

include(CMakePackageConfigHelpers)
install(TARGETS nmpc EXPORT nmpcTargets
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
