# tests/sanitize: the AddressSanitizer + UndefinedBehaviorSanitizer build as one ctest entry
# (a CI build with ASan and UBSan running the unit and scenario tests; docs/guarantees.md).
#   sanitize.asan_ubsan   scripts/sanitize.sh with BUILD_DIR=<build>/asan: configures and builds a
#                         second tree with -DAMB_SANITIZE=address,undefined (-O1 -g1), runs its C++
#                         unit tests and the scenario smoke runs of the sanitized hil_bench.
# It is the longest entry (a second compile of the C++ and the Verilated models; incremental when
# run again). Label `sanitize`: `ctest -LE sanitize` leaves it out of a quick local run. A tree
# that is itself sanitized (AMB_SANITIZE set) does not add it (no nesting).
if(AMB_SANITIZE)
  return()
endif()
option(AMB_TEST_SANITIZE "ctest entry sanitize.asan_ubsan (the sanitizer build, scripts/sanitize.sh)" ON)
if(NOT AMB_TEST_SANITIZE)
  message(STATUS "tests/sanitize: skipped (AMB_TEST_SANITIZE=OFF)")
  return()
endif()
add_test(NAME sanitize.asan_ubsan
         COMMAND "${CMAKE_COMMAND}" -E env "BUILD_DIR=${CMAKE_BINARY_DIR}/asan"
                 "${CMAKE_SOURCE_DIR}/scripts/sanitize.sh"
         WORKING_DIRECTORY "${CMAKE_SOURCE_DIR}")
set_tests_properties(sanitize.asan_ubsan PROPERTIES LABELS sanitize TIMEOUT 3600
                     COST 10000)   # the longest entry: started first when ctest runs tests in parallel
