# Examples a user can copy: each one file, built and run by the test command
# with its outcome asserted (the program's exit status).
foreach(example cart_pole_swing_up)
  add_executable(${example} ${example}.cc)
  target_link_libraries(${example} PRIVATE nmpc::nmpc)
  add_test(NAME example.${example} COMMAND ${example})
endforeach()
