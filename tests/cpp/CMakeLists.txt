find_package(GTest REQUIRED)
add_executable(hes_tests
  test_lookup.cpp
  test_components.cpp
  test_vehicle_input.cpp
  test_cycle.cpp
  test_physics.cpp
  test_shift_retry.cpp
  test_run.cpp
  test_model_options.cpp
  test_triangulation.cpp
  test_prepared.cpp
  test_robustness.cpp
  test_distance_cycle.cpp
  test_vecto_shift.cpp
  test_hot_path.cpp
  test_lookup_paths.cpp)
target_link_libraries(hes_tests PRIVATE hes::core nlohmann_json::nlohmann_json GTest::gtest GTest::gtest_main)
target_compile_definitions(hes_tests PRIVATE
  HES_SOURCE_DIR="${PROJECT_SOURCE_DIR}" HES_TEST_DATA="${PROJECT_SOURCE_DIR}/tests/data")
include(GoogleTest)
gtest_discover_tests(hes_tests)

if(HES_BUILD_CLI)
  # Both command lines: bad input exits 2 with one line naming the field (run_cli_test.cmake).
  add_test(NAME cli_default_run COMMAND ${CMAKE_COMMAND} -DCLI=$<TARGET_FILE:hes_cli>
    -DWORK=${CMAKE_CURRENT_BINARY_DIR}/cli_default -DDATA=${PROJECT_SOURCE_DIR}/tests/data
    -P ${CMAKE_CURRENT_SOURCE_DIR}/run_cli_test.cmake)
endif()

# A separate CMake project finds the installed package and links hes::core (not in a sanitizer
# build: the consumer would need the sanitizer runtime too).
if(NOT HES_SANITIZE)
add_test(NAME find_package_consumer COMMAND ${CMAKE_COMMAND}
  -DBUILD_DIR=${PROJECT_BINARY_DIR} -DWORK=${CMAKE_CURRENT_BINARY_DIR}/consumer
  -DSOURCE=${CMAKE_CURRENT_SOURCE_DIR}/consumer -DGENERATOR=${CMAKE_GENERATOR}
  -P ${CMAKE_CURRENT_SOURCE_DIR}/consumer_test.cmake)
endif()

# The fuzz harnesses (fuzz/) without libFuzzer, over the regression inputs of earlier findings and
# the seed corpus: each finding stays fixed in this build and under the sanitizers.
foreach(name fuzz_vehicle_json fuzz_cycle_csv fuzz_simulate)
  add_executable(replay_${name} ${PROJECT_SOURCE_DIR}/fuzz/${name}.cpp ${PROJECT_SOURCE_DIR}/fuzz/replay_main.cpp)
  target_link_libraries(replay_${name} PRIVATE hes::core nlohmann_json::nlohmann_json)
  target_compile_definitions(replay_${name} PRIVATE HES_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  add_test(NAME fuzz_findings_${name} COMMAND replay_${name}
    ${PROJECT_SOURCE_DIR}/tests/data/fuzz/${name} ${PROJECT_SOURCE_DIR}/fuzz/corpus/${name})
  set_tests_properties(fuzz_findings_${name} PROPERTIES ENVIRONMENT "UBSAN_OPTIONS=halt_on_error=1:print_stacktrace=1")
endforeach()
