# tests/bench: the lock-step scheduler and hil_bench (host/bench).
#   bench.scheduler   GoogleTest (label unit): sample instants, DAC timing, per-clock extensions,
#                     HDL ticks and latency, skip_idle bits, float-loop offsets, seeds; the gain
#                     schedule's rule (hysteresis) and its state-layout check
#                     the sweep's multisine, axis schedule and option checks; ISO 14839 zone limits;
#                     the emulator's state writes between updates only (hil_top)
#   bench.cli         pytest -m unit: bad input (one line, exit code, report completed), LCM log
#                     against the CSV, determinism, --list-scenarios, scripts/plot_run.py
#   bench.scenarios   pytest -m scenario: the paper's tests as gates (paper / ours / margin)
#   bench.unbalance   pytest -m scenario: 6000 rpm with the speed-matched controller design, no touchdown
#   bench.runup       pytest -m scenario: the run-up 0 -> 6000 rpm with gain scheduling on (swaps in order
#                     at sample ticks, HDL vs float, no touchdown) and off (what happens)
#   bench.runup.golden GoogleTest (label scenario): the run-up's HDL DAC words against the golden
#                     controller on the same design schedule, bit for bit, every sample
add_executable(bench_tests test_scheduler.cpp test_gain_schedule.cpp test_sweep.cpp test_emulator_plant.cpp)
target_link_libraries(bench_tests PRIVATE amb_bench GTest::gtest GTest::gtest_main)
target_compile_options(bench_tests PRIVATE -Wall -Wextra)
target_compile_definitions(bench_tests PRIVATE AMB_MODEL_DIR="${AMB_MODEL_DIR}")
add_dependencies(bench_tests model)
add_test(NAME bench.scheduler COMMAND bench_tests)
set_tests_properties(bench.scheduler PROPERTIES LABELS unit TIMEOUT 120
  ENVIRONMENT "AMB_MODEL_DIR=${AMB_MODEL_DIR}")

foreach(kind unit scenario)
  if(kind STREQUAL "unit")
    set(name bench.cli)
  else()
    set(name bench.scenarios)
  endif()
  amb_add_pytest(NAME ${name} FILE tests/bench/test_hil_bench.py MARK ${kind} LABELS ${kind})
  set_property(TEST ${name} APPEND PROPERTY ENVIRONMENT
    "AMB_HIL_BENCH=$<TARGET_FILE:hil_bench>"
    "AMB_LCM_PYTHON_DIR=${CMAKE_BINARY_DIR}/lcm/python")
  set_tests_properties(${name} PROPERTIES TIMEOUT 300)
endforeach()

# bench.outputs: pytest -m unit: output paths that are device nodes, FIFOs, links (made in a temporary
# folder), failed writes, empty paths, two outputs on one file, integers and numbers with their range.
amb_add_pytest(NAME bench.outputs FILE tests/bench/test_outputs.py MARK unit LABELS unit)
set_property(TEST bench.outputs APPEND PROPERTY ENVIRONMENT "AMB_HIL_BENCH=$<TARGET_FILE:hil_bench>")
set_tests_properties(bench.outputs PROPERTIES TIMEOUT 300)

amb_add_pytest(NAME bench.unbalance FILE tests/bench/test_unbalance.py MARK scenario LABELS scenario)
set_property(TEST bench.unbalance APPEND PROPERTY ENVIRONMENT "AMB_HIL_BENCH=$<TARGET_FILE:hil_bench>")
set_tests_properties(bench.unbalance PROPERTIES TIMEOUT 300)

amb_add_pytest(NAME bench.runup FILE tests/bench/test_runup.py MARK scenario LABELS scenario)
set_property(TEST bench.runup APPEND PROPERTY ENVIRONMENT "AMB_HIL_BENCH=$<TARGET_FILE:hil_bench>")
set_tests_properties(bench.runup PROPERTIES TIMEOUT 300)

# The recorder of tests/bench_speed (speed_common: hil_bench's HDL run with every DAC write and
# ADC word kept) is reused for the golden replay.
add_executable(bench_runup_tests test_runup_golden.cpp)
target_link_libraries(bench_runup_tests PRIVATE amb_bench_speed amb_bench GTest::gtest GTest::gtest_main)
target_compile_options(bench_runup_tests PRIVATE -Wall -Wextra)
target_compile_definitions(bench_runup_tests PRIVATE AMB_MODEL_DIR="${AMB_MODEL_DIR}")
add_dependencies(bench_runup_tests model)
add_test(NAME bench.runup.golden COMMAND bench_runup_tests)
set_tests_properties(bench.runup.golden PROPERTIES LABELS scenario TIMEOUT 300
  ENVIRONMENT "AMB_MODEL_DIR=${AMB_MODEL_DIR}")
