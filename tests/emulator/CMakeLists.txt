# The HDL plant emulator against the C++ plant (label emulator): the paper's tests on
# --plant emulator and --plant reduced, --noise off (docs/plant_emulator.md, "Agreement"), and the
# commissioning sweep on both ("The sweep on the chip").
amb_add_pytest(NAME emulator.agreement FILE tests/emulator/test_agreement.py LABELS emulator)
# It also writes reports/emulator/agreement.json, which docs.figures reads: fixture emulator_gate.
set_tests_properties(emulator.agreement PROPERTIES TIMEOUT 3600 FIXTURES_SETUP emulator_gate)
