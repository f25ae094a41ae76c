# tests/modal: modal damping identified from bench runs (scripts/modal_damping.py,
# docs/modal_damping.md).
#   modal.damping  pytest -m accuracy: the identification on gen's linear loop; the linear regime
#                  (noise off, fine ADC, 0.1 pu) against gen/control's eigen-analysis; both flexible
#                  variants above Table II's structural damping; flexible_attenuating below
#                  flexible_balanced in modal rms (Fig. 6 test); the compensation run's modal_decay
if(NOT AMB_BENCH_AVAILABLE)
  message(STATUS "tests/modal: skipped (host/bench is not built)")
  return()
endif()

amb_add_pytest(NAME modal.damping FILE tests/modal/test_modal_damping.py MARK accuracy LABELS accuracy)
set_property(TEST modal.damping APPEND PROPERTY ENVIRONMENT "AMB_HIL_BENCH=$<TARGET_FILE:hil_bench>")
set_tests_properties(modal.damping PROPERTIES TIMEOUT 900)
