# GoogleTest of the host plant (host/plant): one executable, two ctest entries by label.
#   host_plant.unit      model loading and errors, DAC/ADC, delay, determinism, touchdown, unbalance, cost
#   host_plant.accuracy  linear limit vs ZOH, integrator vs a finer step, force field vs the generator
add_executable(host_plant_tests
  alloc_counter.cpp
  test_model.cpp
  test_plant.cpp
  test_accuracy.cpp)
target_link_libraries(host_plant_tests PRIVATE amb_plant GTest::gtest GTest::gtest_main nlohmann_json::nlohmann_json)
target_compile_options(host_plant_tests PRIVATE -Wall -Wextra)
target_compile_definitions(host_plant_tests PRIVATE AMB_MODEL_DIR="${AMB_MODEL_DIR}")
# Count heap allocations inside Plant::step() (Eigen allocates with malloc, not operator new).
target_link_options(host_plant_tests PRIVATE -Wl,--wrap=malloc -Wl,--wrap=calloc -Wl,--wrap=realloc)
add_dependencies(host_plant_tests model)

add_test(NAME host_plant.unit COMMAND host_plant_tests --gtest_filter=-Accuracy*)
add_test(NAME host_plant.accuracy COMMAND host_plant_tests --gtest_filter=Accuracy*)
set_tests_properties(host_plant.unit PROPERTIES LABELS unit TIMEOUT 120
  ENVIRONMENT "AMB_MODEL_DIR=${AMB_MODEL_DIR}")
set_tests_properties(host_plant.accuracy PROPERTIES LABELS accuracy TIMEOUT 120
  ENVIRONMENT "AMB_MODEL_DIR=${AMB_MODEL_DIR}")

# gen/force_field.py and config/bench_plant.toml (pytest, marker unit).
amb_add_pytest(NAME host_plant.bench_plant.unit FILE tests/host_plant/test_bench_plant.py MARK unit LABELS unit)
