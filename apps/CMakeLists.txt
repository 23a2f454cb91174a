add_executable(nmpc_check_jacobians check_jacobians.cc)
target_link_libraries(nmpc_check_jacobians PRIVATE nmpc::nmpc CLI11::CLI11)

add_executable(nmpc_compare compare.cc)
target_link_libraries(nmpc_compare PRIVATE nmpc::nmpc CLI11::CLI11)
