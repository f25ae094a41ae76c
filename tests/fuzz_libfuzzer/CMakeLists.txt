# Coverage-guided fuzzing (libFuzzer, clang -fsanitize=fuzzer,address,undefined) of the C++
# loaders of model artefacts (host/model): plant.json, force_field.json, bench_plant.json
# (model::load_plant_model), controller.json and actuator.json's inverse tables
# (controller::FloatController, InverseTable, on model::ControllerFile and read_inverse_table),
# the MAC program image and the interpolators' table images (golden models' .memh readers).
#
# Two roles of this file:
#  - included from the main build (g++): the ctest entry fuzz.libfuzzer runs run_fuzz.sh, which
#    configures this folder as its own project with clang in <build>/fuzz_libfuzzer, builds the
#    targets and runs each for a bounded number of executions (label `fuzz`; not `unit`, so the
#    sanitizer build does not run it again);
#  - configured by run_fuzz.sh with clang: the targets themselves.
if(NOT CMAKE_SOURCE_DIR STREQUAL CMAKE_CURRENT_SOURCE_DIR)
  find_program(AMB_CLANGXX NAMES clang++ clang++-14)
  if(NOT AMB_CLANGXX)
    message(STATUS "tests/fuzz_libfuzzer: no clang++ (scripts/setup.sh installs it): fuzz.libfuzzer fails until it is there")
    set(AMB_CLANGXX clang++)
  endif()
  add_test(NAME fuzz.libfuzzer
           COMMAND bash "${CMAKE_CURRENT_SOURCE_DIR}/run_fuzz.sh" --build "${CMAKE_BINARY_DIR}/fuzz_libfuzzer"
                   --model "${AMB_MODEL_DIR}" --contract "${AMB_CONTRACT_DIR}" --cxx "${AMB_CLANGXX}")
  set_tests_properties(fuzz.libfuzzer PROPERTIES LABELS fuzz TIMEOUT 1200 COST 2000)
  return()
endif()

cmake_minimum_required(VERSION 3.20)
project(amb_libfuzzer CXX)
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
get_filename_component(AMB_ROOT "${CMAKE_CURRENT_SOURCE_DIR}/../.." ABSOLUTE)
find_package(Eigen3 REQUIRED NO_MODULE)
find_package(nlohmann_json REQUIRED)

set(AMB_FUZZ_FLAGS -g -O1 -fno-omit-frame-pointer -fsanitize=address,undefined -fno-sanitize-recover=undefined)
file(GLOB AMB_FUZZ_GOLDEN "${AMB_ROOT}/host/golden/*.cpp")
file(GLOB AMB_FUZZ_MODEL "${AMB_ROOT}/host/model/*.cpp")
add_library(amb_fuzz_loaders STATIC
  ${AMB_FUZZ_MODEL}
  "${AMB_ROOT}/host/controller/float_controller.cpp" ${AMB_FUZZ_GOLDEN})
if(NOT EXISTS "${AMB_CONTRACT_DIR}/amb_contract.h")
  message(FATAL_ERROR "AMB_CONTRACT_DIR=${AMB_CONTRACT_DIR} has no amb_contract.h: pass the main build's contract folder (run_fuzz.sh --contract)")
endif()
target_include_directories(amb_fuzz_loaders PUBLIC "${AMB_ROOT}/host" "${AMB_CONTRACT_DIR}")
target_link_libraries(amb_fuzz_loaders PUBLIC Eigen3::Eigen nlohmann_json::nlohmann_json)
target_compile_options(amb_fuzz_loaders PUBLIC ${AMB_FUZZ_FLAGS} PRIVATE -fsanitize=fuzzer-no-link)
target_link_options(amb_fuzz_loaders PUBLIC -fsanitize=address,undefined)

set(AMB_FUZZ_TARGETS plant_json force_field_json bench_plant_json controller_json actuator_json program_memh
    interp_memh)
foreach(t IN LISTS AMB_FUZZ_TARGETS)
  add_executable(fuzz_${t} fuzz_${t}.cpp)
  target_link_libraries(fuzz_${t} PRIVATE amb_fuzz_loaders)
  target_compile_options(fuzz_${t} PRIVATE -fsanitize=fuzzer)
  target_link_options(fuzz_${t} PRIVATE -fsanitize=fuzzer)
endforeach()
