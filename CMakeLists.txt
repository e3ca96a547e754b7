cmake_minimum_required(VERSION 3.18)
project(hes VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(HES_BUILD_TESTS "Build the C++ tests (ctest)" ON)
option(HES_BUILD_CLI "Build the hes_cli binary" ON)
option(HES_BUILD_PYTHON "Build the pybind11 module hes._core" OFF)
option(HES_SANITIZE "Build with address and undefined-behaviour sanitizers" OFF)
option(HES_FUZZ "Build the libFuzzer harnesses in fuzz/ (clang; the core with address and undefined-behaviour sanitizers)" OFF)
if(SKBUILD)
  set(HES_BUILD_PYTHON ON)
  set(HES_BUILD_TESTS OFF)
endif()

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(nlohmann_json 3.9 REQUIRED)

if(HES_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
    message(FATAL_ERROR "HES_FUZZ needs clang (libFuzzer): cmake -DCMAKE_CXX_COMPILER=clang++ (scripts/install-fuzz.sh)")
  endif()
  set(HES_BUILD_TESTS OFF)
  set(HES_BUILD_CLI OFF)
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer -g)
  add_link_options(-fsanitize=address,undefined)
endif()

if(HES_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
endif()

# The embedded default vehicle and demonstration cycle, compiled into the library.
set(HES_DEFAULT_VEHICLE_FILE ${CMAKE_CURRENT_SOURCE_DIR}/vehicles/generic_medium_truck_6p3l.json)
set(HES_DEFAULT_CYCLE_FILE ${CMAKE_CURRENT_SOURCE_DIR}/cycles/hes_demo_3phase.csv)
set(HES_DEFAULT_VEHICLE_NAME generic_medium_truck_6p3l.json)
set(HES_DEFAULT_CYCLE_NAME hes_demo_3phase.csv)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${HES_DEFAULT_VEHICLE_FILE} ${HES_DEFAULT_CYCLE_FILE})
function(hes_bytes file out)
  file(READ ${file} hex HEX)
  string(REGEX REPLACE "([0-9a-f][0-9a-f])" "0x\\1," bytes "${hex}")
  set(${out} "${bytes}" PARENT_SCOPE)
endfunction()
hes_bytes(${HES_DEFAULT_VEHICLE_FILE} HES_VEHICLE_BYTES)
hes_bytes(${HES_DEFAULT_CYCLE_FILE} HES_CYCLE_BYTES)
configure_file(cpp/src/embedded_data.cpp.in ${CMAKE_CURRENT_BINARY_DIR}/embedded_data.cpp @ONLY)

# The build id recorded in every result (summary.json tool.build_id): a digest of the source
# files that make the results (cmake/build_id.cmake), recomputed whenever one of them changes.
file(GLOB_RECURSE HES_BUILD_ID_FILES CONFIGURE_DEPENDS RELATIVE ${CMAKE_CURRENT_SOURCE_DIR}
  cpp/*.cpp cpp/*.hpp cpp/*.in python/hes/*.py)
list(APPEND HES_BUILD_ID_FILES CMakeLists.txt cmake/build_id.cmake pyproject.toml
  vehicles/generic_medium_truck_6p3l.json cycles/hes_demo_3phase.csv)
list(TRANSFORM HES_BUILD_ID_FILES PREPEND ${CMAKE_CURRENT_SOURCE_DIR}/ OUTPUT_VARIABLE HES_BUILD_ID_DEPENDS)
set(HES_BUILD_COMPILER "${CMAKE_CXX_COMPILER_ID} ${CMAKE_CXX_COMPILER_VERSION} ${CMAKE_BUILD_TYPE}")
add_custom_command(OUTPUT ${CMAKE_CURRENT_BINARY_DIR}/build_id.cpp
  COMMAND ${CMAKE_COMMAND} -DSOURCE=${CMAKE_CURRENT_SOURCE_DIR} "-DFILES=${HES_BUILD_ID_FILES}"
          "-DCOMPILER=${HES_BUILD_COMPILER}" -DOUT=${CMAKE_CURRENT_BINARY_DIR}/build_id.cpp
          -P ${CMAKE_CURRENT_SOURCE_DIR}/cmake/build_id.cmake
  DEPENDS ${HES_BUILD_ID_DEPENDS}
  COMMENT "Build id from the source files" VERBATIM)

add_library(hes_core STATIC
  cpp/src/lookup/curve.cpp
  cpp/src/lookup/row_map.cpp
  cpp/src/components.cpp
  cpp/src/vehicle_json.cpp
  cpp/src/cycle.cpp
  cpp/src/distance_cycle.cpp
  cpp/src/simulate_distance.cpp
  cpp/src/model/options.cpp
  cpp/src/prepare.cpp
  cpp/src/simulate.cpp
  cpp/src/run.cpp
  cpp/src/sha256.cpp
  cpp/src/text_input.cpp
  cpp/src/lookup/triangulated_map.cpp
  ${CMAKE_CURRENT_BINARY_DIR}/embedded_data.cpp
  ${CMAKE_CURRENT_BINARY_DIR}/build_id.cpp)
add_library(hes::core ALIAS hes_core)
set_target_properties(hes_core PROPERTIES EXPORT_NAME core OUTPUT_NAME hes_core)
target_include_directories(hes_core PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/cpp/include>
  $<INSTALL_INTERFACE:include>)
find_package(Threads REQUIRED)
target_link_libraries(hes_core PUBLIC Eigen3::Eigen Threads::Threads PRIVATE $<BUILD_INTERFACE:nlohmann_json::nlohmann_json>)
target_compile_options(hes_core PRIVATE -Wall -Wextra)

if(HES_BUILD_CLI)
  find_package(CLI11 REQUIRED)
  add_executable(hes_cli cpp/cli/main.cpp)
  target_link_libraries(hes_cli PRIVATE hes::core CLI11::CLI11)
  target_compile_options(hes_cli PRIVATE -Wall -Wextra)
endif()

if(HES_BUILD_PYTHON)
  find_package(Python 3.9 REQUIRED COMPONENTS Interpreter Development.Module)
  find_package(pybind11 CONFIG REQUIRED)
  pybind11_add_module(_core cpp/python/module.cpp cpp/python/register_errors.cpp cpp/python/register_fields.cpp
    cpp/python/register_inputs.cpp cpp/python/register_run.cpp cpp/python/register_prepared.cpp)
  target_link_libraries(_core PRIVATE hes::core nlohmann_json::nlohmann_json)
  target_compile_options(_core PRIVATE -Wall -Wextra)
endif()

if(SKBUILD)
  install(TARGETS _core DESTINATION hes)
  if(HES_BUILD_CLI)
    install(TARGETS hes_cli DESTINATION ${SKBUILD_SCRIPTS_DIR})
  endif()
else()
  # C++ package: find_package(hes CONFIG) then link hes::core.
  include(GNUInstallDirs)
  include(CMakePackageConfigHelpers)
  install(TARGETS hes_core EXPORT hesTargets ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR})
  if(HES_BUILD_CLI)
    install(TARGETS hes_cli RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
  endif()
  install(DIRECTORY cpp/include/hes DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
  install(EXPORT hesTargets NAMESPACE hes:: DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/hes)
  configure_package_config_file(cpp/hesConfig.cmake.in ${CMAKE_CURRENT_BINARY_DIR}/hesConfig.cmake
    INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/hes)
  write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/hesConfigVersion.cmake COMPATIBILITY SameMinorVersion)
  install(FILES ${CMAKE_CURRENT_BINARY_DIR}/hesConfig.cmake ${CMAKE_CURRENT_BINARY_DIR}/hesConfigVersion.cmake
    DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/hes)
endif()

if(NOT SKBUILD AND NOT HES_FUZZ)
  add_executable(hes_bench benchmarks/bench_core.cpp)
  target_link_libraries(hes_bench PRIVATE hes::core)
endif()

if(HES_FUZZ)
  add_subdirectory(fuzz)
endif()

if(HES_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests/cpp)
endif()
