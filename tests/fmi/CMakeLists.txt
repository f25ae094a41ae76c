# tests/fmi: the FMUs of host/fmi checked by FMPy, an independent FMI client (docs/fmi.md).
#   fmi.fmpy   pytest (label fmi): FMPy's validation of both model descriptions, fmpy.simulate_fmu of
#              each, the closed loop of the two (docs/fmi.md's script) against hil_bench --scenario
#              disturbance, the controller alone on a recorded --csv --csv-words trace, bad input
amb_add_pytest(NAME fmi.fmpy FILE tests/fmi/test_fmi.py LABELS fmi)
set_property(TEST fmi.fmpy APPEND PROPERTY ENVIRONMENT
  "AMB_HIL_BENCH=$<TARGET_FILE:hil_bench>" "AMB_FMU_DIR=${CMAKE_BINARY_DIR}/fmu")
set_tests_properties(fmi.fmpy PROPERTIES TIMEOUT 300)
