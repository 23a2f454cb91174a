# A downstream project: finds the installed toolkit and uses its model API,
# and nmpc::ipopt when the toolkit was built with Ipopt.
cmake_minimum_required(VERSION 3.16)
project(nmpc_consumer LANGUAGES CXX)
find_package(nmpc REQUIRED)
add_executable(consumer main.cc)
target_link_libraries(consumer PRIVATE nmpc::nmpc)
if(TARGET nmpc::ipopt)
  add_executable(consumer_ipopt ipopt_main.cc)
  target_link_libraries(consumer_ipopt PRIVATE nmpc::ipopt)
endif()
