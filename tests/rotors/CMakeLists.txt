# tests/rotors: the example rotors of examples/rotors/ taken through the whole flow (label rotors):
# a copy of config/ with the rotor's file as rotor.toml, `python -m gen design --write`,
# `python -m gen build`, then hil_bench with the paper's scenarios and every flexible variant in
# the disturbance test: stable, no touchdown, and gen's acceptance agreeing with the bench's verdict.
foreach(rotor long_soft short_stiff overhung_disc)
  amb_add_pytest(NAME rotors.${rotor} FILE tests/rotors/test_rotors.py MARK rotors LABELS rotors)
  set_property(TEST rotors.${rotor} APPEND PROPERTY ENVIRONMENT
    "AMB_HIL_BENCH=$<TARGET_FILE:hil_bench>" "AMB_ROTOR=${rotor}"
    "AMB_ROTORS_WORK=${CMAKE_BINARY_DIR}/rotors")
  set_tests_properties(rotors.${rotor} PROPERTIES TIMEOUT 1200)
endforeach()
