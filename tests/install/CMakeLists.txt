# A downstream project: finds the installed toolkit and uses its model API.
cmake_minimum_required(VERSION 3.16)
project(nmpc_consumer LANGUAGES CXX)
find_package(nmpc REQUIRED)
add_executable(consumer main.cc)
target_link_libraries(consumer PRIVATE nmpc::nmpc)
