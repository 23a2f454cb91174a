# libFuzzer targets, one per parser the toolkit has (scripts/fuzz.sh builds
# and runs them with clang, AddressSanitizer and UBSan; seed corpora in
# corpus/<target>/).
foreach(target gp_file cli scenario_file urdf)
  add_executable(nmpc_fuzz_${target} ${target}_fuzz.cc)
  target_link_options(nmpc_fuzz_${target} PRIVATE -fsanitize=fuzzer)
  target_compile_features(nmpc_fuzz_${target} PRIVATE cxx_std_17)
endforeach()
target_link_libraries(nmpc_fuzz_gp_file PRIVATE nmpc::nmpc)
target_link_libraries(nmpc_fuzz_scenario_file PRIVATE nmpc::scenario)
target_link_libraries(nmpc_fuzz_cli PRIVATE CLI11::CLI11)
target_link_libraries(nmpc_fuzz_urdf PRIVATE nmpc::urdf)
target_include_directories(nmpc_fuzz_cli PRIVATE ${PROJECT_SOURCE_DIR}/apps)
