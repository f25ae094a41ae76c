# tests/sweep: the commissioning measurement (hil_bench --scenario sweep, docs/commissioning.md).
#   sweep.prediction  pytest -m unit: gen/sensitivity.py's S_jj is what H1 measures on gen's own loop
#                     (simulated from its periodic steady state), it stays within the return
#                     difference, the ISO 14839-3 zones, the command line (print, plot, json, one-line
#                     errors), the gate's coverage factor on the H1 estimator (Monte Carlo)
#   campaign.wildcard pytest -m unit (tests/campaign/test_campaign_wildcard.py): a "*" in a collected key
#                     (frequency_response.*.peak_db -> peak_db_bearing_a_x ...), its errors, the worker
#                     and the table with a stand-in hil_bench; campaigns/stability_margin_map.toml loads
#   sweep.run.VARIANT fixtures (label accuracy): the sweep of each variant into reports/sweep/VARIANT.json
#                     and .csv, the short configuration below
#   sweep.accuracy    pytest -m accuracy: every axis's measured |S| against gen's prediction within the
#                     derived tolerance; its preconditions; the gate fails a controller 1 dB off
amb_add_pytest(NAME sweep.prediction FILE tests/sweep/test_sensitivity.py MARK unit LABELS unit)
set_tests_properties(sweep.prediction PROPERTIES TIMEOUT 300)
amb_add_pytest(NAME campaign.wildcard FILE tests/campaign/test_campaign_wildcard.py MARK unit LABELS unit)
set_tests_properties(campaign.wildcard PROPERTIES TIMEOUT 120)

# The short sweep of CI: 1024-sample periods (19.5 Hz lines, 42 of them from 19.5 Hz to 2.5 kHz), one
# settling period and 16 averaged per axis, 4 axes: 3.48 s simulated a variant, ~17 CPU-s with the
# 4-lane controller (docs/commissioning.md has the measured cost). The flexible variants' sensor-noise
# gain makes their coherence at the default 0.05 pu rms too low on half the lines; 0.1 pu rms brings
# 40 of 42 above 0.9 (their rms current under excitation ~0.13 pu, inside the gate's small-signal
# bound); rigid keeps 0.05 pu (coherence > 0.99, 0.088 pu rms current).
set(AMB_SWEEP_ARGS --lanes 4 --sweep-period-samples 1024 --sweep-periods 16)
set(AMB_SWEEP_DIR "${AMB_REPORT_DIR}/sweep")
set(AMB_SWEEP_VARIANTS rigid flexible_balanced flexible_attenuating flexible_compensated)
file(MAKE_DIRECTORY "${AMB_SWEEP_DIR}")
set(outputs "")
foreach(variant IN LISTS AMB_SWEEP_VARIANTS)
  list(APPEND outputs "${AMB_SWEEP_DIR}/${variant}.json" "${AMB_SWEEP_DIR}/${variant}.csv")
endforeach()
# A run that fails before it writes leaves no report of an earlier run behind.
add_test(NAME sweep.clean COMMAND ${CMAKE_COMMAND} -E rm -f ${outputs})
set_tests_properties(sweep.clean PROPERTIES FIXTURES_SETUP sweep_clean LABELS accuracy)
set(fixtures "")
foreach(variant IN LISTS AMB_SWEEP_VARIANTS)
  if(variant STREQUAL "rigid")
    set(amplitude 0.05)
  else()
    set(amplitude 0.1)
  endif()
  add_test(NAME sweep.run.${variant}
           COMMAND hil_bench --scenario sweep --controller ${variant} ${AMB_SWEEP_ARGS} --sweep-amplitude ${amplitude}
                   --report "${AMB_SWEEP_DIR}/${variant}.json" --csv "${AMB_SWEEP_DIR}/${variant}.csv")
  set_tests_properties(sweep.run.${variant} PROPERTIES FIXTURES_REQUIRED sweep_clean
                       FIXTURES_SETUP sweep_${variant} LABELS accuracy TIMEOUT 300)
  list(APPEND fixtures sweep_${variant})
endforeach()
amb_add_pytest(NAME sweep.accuracy FILE tests/sweep/test_sweep_gate.py MARK accuracy LABELS accuracy
               DEPENDS_FIXTURES ${fixtures})
set_tests_properties(sweep.accuracy PROPERTIES TIMEOUT 300)

# sweep.spoiled  pytest -m accuracy: docs/commissioning.md's recipe, run: the sweep of rigid on a program
#                image with one coefficient scaled 1.5x (spoil_program.py), judged by the gate from a
#                scratch report folder, fails on bearing_a_x
amb_add_pytest(NAME sweep.spoiled FILE tests/sweep/test_sweep_spoiled.py MARK accuracy LABELS accuracy)
string(REPLACE ";" " " sweep_args "${AMB_SWEEP_ARGS}")
set_property(TEST sweep.spoiled APPEND PROPERTY ENVIRONMENT "AMB_HIL_BENCH=$<TARGET_FILE:hil_bench>"
  "AMB_SWEEP_ARGS=${sweep_args}")
set_tests_properties(sweep.spoiled PROPERTIES TIMEOUT 600)
