# Bad input tried systematically (docs/guarantees.md): property-based tests of the generator's TOML
# and .memh loaders (hypothesis), and a randomized GoogleTest (fixed seed) of the C++ JSON and
# .memh loaders. All ctest label `unit`; TIMEOUTs turn a hang into a failure.
add_executable(fuzz_loader_tests test_json_fuzz.cpp)
target_link_libraries(fuzz_loader_tests PRIVATE amb_plant amb_controller_ref amb_golden GTest::gtest GTest::gtest_main
                      nlohmann_json::nlohmann_json)
target_compile_options(fuzz_loader_tests PRIVATE -Wall -Wextra)
target_compile_definitions(fuzz_loader_tests PRIVATE AMB_MODEL_DIR="${AMB_MODEL_DIR}")
add_dependencies(fuzz_loader_tests model)
add_test(NAME fuzz.cpp_loaders COMMAND fuzz_loader_tests)
# ~12 s here, ~60 s in the AddressSanitizer build (scripts/sanitize.sh); the TIMEOUT catches a hang.
set_tests_properties(fuzz.cpp_loaders PROPERTIES LABELS unit TIMEOUT 300 ENVIRONMENT "AMB_MODEL_DIR=${AMB_MODEL_DIR}")

amb_add_pytest(NAME fuzz.config FILE tests/fuzz/test_config_fuzz.py MARK unit LABELS unit)
amb_add_pytest(NAME fuzz.memh FILE tests/fuzz/test_memh_fuzz.py MARK unit LABELS unit)
set_tests_properties(fuzz.config fuzz.memh PROPERTIES TIMEOUT 240)

# The command-line fuzzer (tests/fuzz/cli_fuzz.py, docs/testing.md): the kept regression command lines,
# then a short deterministic sample (seed 1) over hil_bench, python -m gen and python -m campaign,
# generated from their option declarations; every path in a scratch folder it makes. Label fuzz
# (~1.5 min here; the TIMEOUT catches a hang). The long form: scripts/fuzz_cli.sh --runs 10000.
add_test(NAME fuzz.cli COMMAND ${AMB_PYTHON} "${CMAKE_SOURCE_DIR}/tests/fuzz/cli_fuzz.py" --runs 90 --seed 1 --timeout 60
         WORKING_DIRECTORY ${CMAKE_SOURCE_DIR})
set_tests_properties(fuzz.cli PROPERTIES LABELS fuzz TIMEOUT 300
  ENVIRONMENT "AMB_HIL_BENCH=$<TARGET_FILE:hil_bench>;AMB_MODEL_DIR=${AMB_MODEL_DIR};PYTHONDONTWRITEBYTECODE=1;MPLBACKEND=Agg")
