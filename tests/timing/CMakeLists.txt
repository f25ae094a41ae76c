# Timing gates (label timing): every HDL top placed and routed on an ECP5-85 speed 6 at the paper's
# 100 MHz (scripts/fpga_timing.py, hdl/fpga_timing.cmake, docs/fpga_timing.md).
#  - timing.fpga.build: the fixture, builds target fpga_timing (three placer seeds for the
#    controller tops, one for the others; cached results are not placed again)
#  - timing.fpga.fmax: the gate, worst-seed Fmax >= 100 MHz for every expected top
#  - timing.fpga.flow: the flow's failure reporting and critical-path sums
#
# The place-and-route gate runs by default. A cold flow (13 syntheses and 21 place-and-routes) takes
# ~600 CPU s, ~5 minutes on the two cores when idle; its results are cached by design hash under
# ~/.cache/amb-hil/fpga-timing ($AMB_FPGA_TIMING_CACHE), so a tree whose HDL and tables did not
# change is not placed again (CI on this machine). -DAMB_TEST_FPGA_TIMING=OFF leaves it out; the
# flow's own failure-reporting test runs either way.
option(AMB_TEST_FPGA_TIMING "ctest places and routes every HDL top and gates Fmax >= 100 MHz" ON)
if(AMB_TEST_FPGA_TIMING)
  add_test(NAME timing.fpga.build COMMAND ${CMAKE_COMMAND} --build ${CMAKE_BINARY_DIR} --target fpga_timing)
  # the flow runs two tools at once: nothing else beside it on the two cores; a cold cache takes
  # tens of minutes on a busy machine
  set_tests_properties(timing.fpga.build PROPERTIES FIXTURES_SETUP fpga_timing LABELS timing
                       RUN_SERIAL TRUE TIMEOUT 5400 RESOURCE_LOCK build_tree)
  amb_add_pytest(NAME timing.fpga.fmax FILE tests/timing/test_fpga_timing.py LABELS timing
                 DEPENDS_FIXTURES fpga_timing)
endif()
amb_add_pytest(NAME timing.fpga.flow FILE tests/timing/test_fpga_timing_flow.py LABELS timing)
