include(GNUInstallDirs)

add_executable(nmpc_check_jacobians check_jacobians.cc check_jacobians_urdf.cc)
target_include_directories(nmpc_check_jacobians PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(nmpc_check_jacobians PRIVATE nmpc::nmpc nmpc::urdf CLI11::CLI11)

find_package(TBB QUIET CONFIG)
nmpc_require(TBB_FOUND "oneTBB" libtbb-dev)
add_executable(nmpc_compare compare.cc chain_compare.cc sweep.cc common/experiment.cc)
target_include_directories(nmpc_compare PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(nmpc_compare PRIVATE nmpc::scenario CLI11::CLI11 TBB::tbb)
# The shipped scenario files (scenarios/): --scenario <name> reads <dir>/<name>.yaml,
# the installed ones (<datadir>/nmpc/scenarios, found relative to the installed
# program) first.
file(RELATIVE_PATH _nmpc_bin_to_scenarios ${CMAKE_INSTALL_FULL_BINDIR}
     ${CMAKE_INSTALL_FULL_DATADIR}/nmpc/scenarios)
target_compile_definitions(nmpc_compare PRIVATE
                           NMPC_SCENARIO_DIR="${PROJECT_SOURCE_DIR}/scenarios"
                           NMPC_INSTALLED_SCENARIO_DIR="${_nmpc_bin_to_scenarios}")
if(NMPC_WITH_IPOPT)
  target_link_libraries(nmpc_compare PRIVATE nmpc::ipopt)
  target_compile_definitions(nmpc_compare PRIVATE NMPC_HAVE_IPOPT)
endif()
# URDF robots' scenarios (scenarios/panda.yaml) need the URDF reader.
if(TARGET nmpc::urdf)
  target_link_libraries(nmpc_compare PRIVATE nmpc::urdf)
  target_compile_definitions(nmpc_compare PRIVATE NMPC_HAVE_URDF)
endif()

# cmake --install puts both programs in <prefix>/bin and the shipped scenario
# files in <prefix>/share/nmpc/scenarios, where an installed nmpc_compare
# looks first.
install(TARGETS nmpc_check_jacobians nmpc_compare RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(DIRECTORY ${PROJECT_SOURCE_DIR}/scenarios/ DESTINATION ${CMAKE_INSTALL_DATADIR}/nmpc/scenarios
        FILES_MATCHING PATTERN "*.yaml")
