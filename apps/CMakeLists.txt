add_executable(nmpc_check_jacobians check_jacobians.cc)
target_link_libraries(nmpc_check_jacobians PRIVATE nmpc::nmpc CLI11::CLI11)

add_executable(nmpc_compare compare.cc)
target_link_libraries(nmpc_compare PRIVATE nmpc::nmpc CLI11::CLI11)
if(NMPC_WITH_IPOPT)
  target_link_libraries(nmpc_compare PRIVATE nmpc::ipopt)
  target_compile_definitions(nmpc_compare PRIVATE NMPC_HAVE_IPOPT)
endif()
