# Examples a user can copy: each one file, built and run by the test command
# with its outcome asserted (the program's exit status).
foreach(example cart_pole_swing_up arm_end_effector unicycle_obstacle)
  if(example STREQUAL unicycle_obstacle AND NOT TARGET nmpc::ipopt)
    continue()  # compares the SQP with Ipopt: needs nmpc::ipopt
  endif()
  add_executable(${example} ${example}.cc)
  target_link_libraries(${example} PRIVATE nmpc::nmpc)
  if(example STREQUAL unicycle_obstacle)
    target_link_libraries(${example} PRIVATE nmpc::ipopt)
  endif()
  add_test(NAME example.${example} COMMAND ${example})
endforeach()
