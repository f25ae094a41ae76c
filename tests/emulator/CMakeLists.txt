# The HDL plant emulator against the C++ plant (label emulator): the paper's tests on
# --plant emulator and --plant reduced, --noise off (docs/plant_emulator.md, "Agreement").
amb_add_pytest(NAME emulator.agreement FILE tests/emulator/test_agreement.py LABELS emulator)
set_tests_properties(emulator.agreement PROPERTIES TIMEOUT 3600)
