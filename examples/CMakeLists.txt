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

# The Panda from its URDF under the file's joint limits: needs nmpc::urdf.
if(TARGET nmpc::urdf)
  add_executable(panda_reach panda_reach.cc)
  target_link_libraries(panda_reach PRIVATE nmpc::nmpc nmpc::urdf)
  target_compile_definitions(panda_reach PRIVATE
                             NMPC_PANDA_URDF="${PROJECT_SOURCE_DIR}/urdf/panda.urdf")
  add_test(NAME example.panda_reach COMMAND panda_reach)
endif()
