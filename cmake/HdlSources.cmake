# One source list per HDL top, in the order the tools read them. Every CMake user takes its top's
# list from here: the Verilated builds (verilator/*.cmake), the Yosys resource runs (hdl/*.cmake)
# and the FPGA flow's tops file (hdl/fpga_timing.cmake -> build/fpga_timing_tops.json, which
# scripts/fpga_timing.py reads). Adding a file to a top is one edit here.
set(AMB_HDL_DIR "${CMAKE_SOURCE_DIR}/hdl")
# mac_engine (section VI-B, Table IV): the engine, its lanes and their block RAMs
set(AMB_HDL_MAC_ENGINE "${AMB_HDL_DIR}/mac_engine.sv" "${AMB_HDL_DIR}/mac_lane.sv" "${AMB_HDL_DIR}/dp_bram.sv")
# plant_emulator: the plant's state-space model on the MAC engine
set(AMB_HDL_PLANT_EMULATOR "${AMB_HDL_DIR}/plant_emulator.sv" ${AMB_HDL_MAC_ENGINE})
# the force-field interpolators (section VI-A, Table III)
set(AMB_HDL_INTERP_COMMON
    "${AMB_HDL_DIR}/interp_axis_clamp.sv" "${AMB_HDL_DIR}/interp_batch_stats.sv" "${AMB_HDL_DIR}/interp_limit.sv")
set(AMB_HDL_INTERP_BILINEAR "${AMB_HDL_DIR}/interp_bilinear.sv" ${AMB_HDL_INTERP_COMMON})
set(AMB_HDL_INTERP_QUADRATIC "${AMB_HDL_DIR}/interp_quadratic.sv" "${AMB_HDL_DIR}/interp_saturate.sv"
    ${AMB_HDL_INTERP_COMMON})
# amb_controller (sections V-VI): sample timer, compensation, the MAC engine and both interpolators
set(AMB_HDL_AMB_CONTROLLER
  "${AMB_HDL_DIR}/amb_controller.sv" "${AMB_HDL_DIR}/amb_sample_timer.sv" "${AMB_HDL_DIR}/amb_compensation.sv"
  ${AMB_HDL_MAC_ENGINE}
  "${AMB_HDL_DIR}/interp_bilinear.sv" "${AMB_HDL_DIR}/interp_quadratic.sv" "${AMB_HDL_DIR}/interp_axis_clamp.sv"
  "${AMB_HDL_DIR}/interp_limit.sv" "${AMB_HDL_DIR}/interp_saturate.sv" "${AMB_HDL_DIR}/interp_batch_stats.sv")
