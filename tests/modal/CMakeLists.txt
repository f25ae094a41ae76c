# tests/modal: modal damping identified from bench runs (scripts/modal_damping.py,
# docs/modal_damping.md).
#   modal.damping  pytest -m accuracy: the identification on gen's linear loop; the linear regime
#                  (noise off, fine ADC, 0.1 pu) against gen/control's eigen-analysis; both flexible
#                  variants above Table II's structural damping; flexible_attenuating below
#                  flexible_balanced in modal rms (Fig. 6 test); the compensation run's modal_decay
#   modal.full_plant  pytest -m unit: --plant full writes every bending mode beyond the 4th into the
#                  CSV (the reduced plant's header stays the LCM fields) and modal_damping.py
#                  identifies each near its open-loop frequency (a 50 ms run)
# Each writes what its gates compared to reports/modal/NAME.gate.json (damping, full_plant, spoiled),
# which docs.figures reads (docs/modal_damping.md): fixture modal_gate.
amb_add_pytest(NAME modal.damping FILE tests/modal/test_modal_damping.py MARK accuracy LABELS accuracy)
set_property(TEST modal.damping APPEND PROPERTY ENVIRONMENT "AMB_HIL_BENCH=$<TARGET_FILE:hil_bench>")
set_tests_properties(modal.damping PROPERTIES TIMEOUT 900 FIXTURES_SETUP modal_gate)

amb_add_pytest(NAME modal.full_plant FILE tests/modal/test_modal_full_plant.py MARK unit LABELS unit)
set_property(TEST modal.full_plant APPEND PROPERTY ENVIRONMENT "AMB_HIL_BENCH=$<TARGET_FILE:hil_bench>"
  "AMB_LCM_PYTHON_DIR=${CMAKE_BINARY_DIR}/lcm/python")
set_tests_properties(modal.full_plant PROPERTIES TIMEOUT 120 FIXTURES_SETUP modal_gate)

# modal.spoiled  pytest -m accuracy: docs/modal_damping.md's recipe, run: the linear-regime gate fails
#                on spoil_mode2.py's model (observer without its 2nd-mode gains), in the same report
#                folder as a passing run on the good model before and after it; the spoiled run's x2
#                figures go to reports/modal/spoiled.gate.json
amb_add_pytest(NAME modal.spoiled FILE tests/modal/test_modal_spoiled.py MARK accuracy LABELS accuracy)
set_property(TEST modal.spoiled APPEND PROPERTY ENVIRONMENT "AMB_HIL_BENCH=$<TARGET_FILE:hil_bench>")
set_tests_properties(modal.spoiled PROPERTIES TIMEOUT 900 FIXTURES_SETUP modal_gate)
