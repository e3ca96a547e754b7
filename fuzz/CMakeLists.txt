# libFuzzer harnesses (cmake -DHES_FUZZ=ON with clang; scripts/fuzz.sh builds and runs them).
foreach(name fuzz_vehicle_json fuzz_cycle_csv fuzz_simulate)
  add_executable(${name} ${name}.cpp)
  target_link_libraries(${name} PRIVATE hes::core nlohmann_json::nlohmann_json)
  target_compile_definitions(${name} PRIVATE HES_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  target_link_options(${name} PRIVATE -fsanitize=fuzzer)
endforeach()
