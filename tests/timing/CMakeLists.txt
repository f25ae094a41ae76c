# Timing gates (label timing): every HDL top placed and routed on an ECP5-85 speed 6 at the paper's
# 100 MHz (scripts/fpga_timing.py, hdl/fpga_timing.cmake, docs/fpga_timing.md).
#  - timing.fpga.build: the fixture, builds target fpga_timing (three placer seeds for the
#    controller tops, one for the others; cached results are not placed again)
#  - timing.fpga.fmax: the gate, worst-seed Fmax >= 100 MHz for every expected top
#  - timing.fpga.flow: the flow's failure reporting and critical-path sums
add_test(NAME timing.fpga.build COMMAND ${CMAKE_COMMAND} --build ${CMAKE_BINARY_DIR} --target fpga_timing)
# the flow runs two tools at once: nothing else beside it on the two cores; a cold cache takes
# tens of minutes on a busy machine
set_tests_properties(timing.fpga.build PROPERTIES FIXTURES_SETUP fpga_timing LABELS timing
                     RUN_SERIAL TRUE TIMEOUT 5400)
amb_add_pytest(NAME timing.fpga.fmax FILE tests/timing/test_fpga_timing.py LABELS timing
               DEPENDS_FIXTURES fpga_timing)
amb_add_pytest(NAME timing.fpga.flow FILE tests/timing/test_fpga_timing_flow.py LABELS timing)
