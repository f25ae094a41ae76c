# FPGA implementation flow: every HDL top and parameter set the bench uses, synthesised with Yosys
# synth_ecp5 and placed and routed with nextpnr-ecp5 on an ECP5-85 speed 6 at 100 MHz, out of
# context (scripts/fpga_timing.py, docs/fpga_timing.md).
#  - fpga_timing: three placer seeds for the amb_controller tops, hil_top and the nonlinear
#    emulator, one for the others
#  - fpga_timing_full: three seeds for every top
#  -> build/reports/fpga_timing.json (ctest label timing: tests/timing)
# The tops take their source lists from cmake/HdlSources.cmake and their resource reports from the
# other hdl/*.cmake parts, which are included after this one (alphabetical order), so the tops file is
# written at the end of the hdl/ directory.
set(AMB_FPGA_TIMING_TOPS "${CMAKE_BINARY_DIR}/fpga_timing_tops.json")
set(AMB_FPGA_TIMING_REPORT "${AMB_REPORT_DIR}/fpga_timing.json")
set(AMB_FPGA_TIMING_SCRIPT "${CMAKE_SOURCE_DIR}/scripts/fpga_timing.py")

# amb_fpga_timing_top(NAME top [PARAMS N=V ...] FILES f ... [DATA src=dest ...] [CI_SEEDS n]
#                     [XC2VP report.json]): one entry of the tops file. DATA copies src/*.memh into
#                     dest (relative to the stage folder), the path a string parameter names.
function(amb_fpga_timing_top name top)
  cmake_parse_arguments(T "" "CI_SEEDS;XC2VP" "PARAMS;FILES;DATA" ${ARGN})
  if(NOT T_CI_SEEDS)
    set(T_CI_SEEDS 1)
  endif()
  set(entry "{}")
  string(JSON entry SET "${entry}" name "\"${name}\"")
  string(JSON entry SET "${entry}" top "\"${top}\"")
  string(JSON entry SET "${entry}" ci_seeds "${T_CI_SEEDS}")
  foreach(key files params data)
    string(JSON entry SET "${entry}" ${key} "[]")
  endforeach()
  set(i 0)
  foreach(f IN LISTS T_FILES)
    string(JSON entry SET "${entry}" files ${i} "\"${f}\"")
    math(EXPR i "${i} + 1")
  endforeach()
  set(i 0)
  foreach(p IN LISTS T_PARAMS)
    string(REPLACE "\"" "\\\"" p "${p}")
    string(JSON entry SET "${entry}" params ${i} "\"${p}\"")
    math(EXPR i "${i} + 1")
  endforeach()
  set(i 0)
  foreach(d IN LISTS T_DATA)
    string(REPLACE "=" ";" pair "${d}")
    list(GET pair 0 src)
    list(GET pair 1 dest)
    string(JSON entry SET "${entry}" data ${i} "{\"src\": \"${src}\", \"dest\": \"${dest}\"}")
    math(EXPR i "${i} + 1")
  endforeach()
  if(T_XC2VP)
    string(JSON entry SET "${entry}" xc2vp_report "\"${T_XC2VP}\"")
  endif()
  set_property(GLOBAL APPEND PROPERTY AMB_FPGA_TIMING_ENTRIES "${entry}")
endfunction()

function(amb_fpga_timing_define)
  set(yosys_dir "${AMB_REPORT_DIR}/yosys")
  # in this order: the slowest first (the flow works down the list)
  # the controller as the bench builds it (verilator/amb_controller.cmake): both interpolators, 1 and 4 lanes
  foreach(lanes 1 4)
    foreach(quadratic 0 1)
      if(quadratic)
        set(method quadratic)
      else()
        set(method sum_of_areas)
      endif()
      set(xc2vp "")
      if(lanes EQUAL 1 AND NOT quadratic)
        set(xc2vp XC2VP "${yosys_dir}/amb_controller.json")
      endif()
      amb_fpga_timing_top(amb_controller_${method}_lanes${lanes} amb_controller
        PARAMS LANES=${lanes} INTERP_QUADRATIC=${quadratic}
               "BILINEAR_TABLE_DIR=\"interp/bilinear\"" "QUADRATIC_TABLE_DIR=\"interp/quadratic\""
        FILES ${AMB_HDL_AMB_CONTROLLER}
        DATA "${AMB_MODEL_DIR}/interp/bilinear=interp/bilinear" "${AMB_MODEL_DIR}/interp/quadratic=interp/quadratic"
        CI_SEEDS 3 ${xc2vp})
    endforeach()
  endforeach()

  # the closed chip (hdl/hil_top.sv: the 1-lane controller and the nonlinear plant emulator) and the
  # emulator alone, with the generated tables and programs (docs/plant_emulator.md). Yosys elaborates
  # every module with its default parameters when it reads it ($readmemh included), so the files are
  # staged at the default paths (plant_emulator_nonlinear/..., interp/...), the ones passed too.
  set(emu_data "${AMB_EMULATOR_NL_DIR}/lanes4=plant_emulator_nonlinear/lanes4"
               "${AMB_EMULATOR_NL_DIR}/table=plant_emulator_nonlinear/table"
               "${AMB_MODEL_DIR}/interp/bilinear=interp/bilinear")
  amb_fpga_timing_top(hil_top hil_top
    PARAMS LANES=1 INTERP_QUADRATIC=0 ${AMB_EMULATOR_NL_FLOW_PARAMS}
           "BILINEAR_TABLE_DIR=\"interp/bilinear\"" "QUADRATIC_TABLE_DIR=\"interp/quadratic\""
           "EMU_IMAGE_DIR=\"plant_emulator_nonlinear/lanes4\"" "EMU_TABLE_DIR=\"plant_emulator_nonlinear/table\""
    FILES ${AMB_HDL_HIL_TOP}
    DATA ${emu_data} "${AMB_MODEL_DIR}/interp/quadratic=interp/quadratic"
    CI_SEEDS 3)
  amb_fpga_timing_top(plant_emulator_nonlinear plant_emulator_nonlinear
    PARAMS ${AMB_EMULATOR_NL_FLOW_PARAMS}
           "IMAGE_DIR=\"plant_emulator_nonlinear/lanes4\"" "TABLE_DIR=\"plant_emulator_nonlinear/table\""
    FILES ${AMB_HDL_PLANT_EMULATOR_NONLINEAR}
    DATA ${emu_data}
    XC2VP "${yosys_dir}/plant_emulator_nonlinear.json"
    CI_SEEDS 3)
  # the interpolators of Table III with the generated tables
  foreach(method bilinear quadratic)
    string(TOUPPER "${method}" upper)
    amb_fpga_timing_top(interp_${method} interp_${method}
      PARAMS "TABLE_DIR=\"interp/${method}\""
      FILES ${AMB_HDL_INTERP_${upper}}
      DATA "${AMB_MODEL_DIR}/interp/${method}=interp/${method}"
      XC2VP "${yosys_dir}/interp_${method}.json")
  endforeach()
  # the plant emulator of Table IV, with the plant's program image
  amb_fpga_timing_top(plant_emulator plant_emulator
    PARAMS LANES=1 "IMAGE_DIR=\"model/plant_emulator/lanes1\""
    FILES ${AMB_HDL_PLANT_EMULATOR}
    DATA "${AMB_MODEL_DIR}/plant_emulator/lanes1=model/plant_emulator/lanes1"
    XC2VP "${yosys_dir}/plant_emulator.json")
  # the MAC engine as the plant emulator and the controller instantiate it
  foreach(lanes 1 2 4)
    foreach(banks 1 2)
      set(xc2vp "")
      if(lanes EQUAL 1 AND banks EQUAL 1)
        set(xc2vp XC2VP "${yosys_dir}/mac_engine.json")
      elseif(lanes EQUAL 1)
        set(xc2vp XC2VP "${yosys_dir}/mac_engine_banks2.json")
      endif()
      amb_fpga_timing_top(mac_engine_lanes${lanes}_banks${banks} mac_engine
        PARAMS LANES=${lanes} PROG_BANKS=${banks} FILES ${AMB_HDL_MAC_ENGINE} ${xc2vp})
    endforeach()
  endforeach()
  get_property(entries GLOBAL PROPERTY AMB_FPGA_TIMING_ENTRIES)
  set(doc "{\"tops\": []}")
  set(i 0)
  foreach(e IN LISTS entries)
    string(JSON doc SET "${doc}" tops ${i} "${e}")
    math(EXPR i "${i} + 1")
  endforeach()
  file(CONFIGURE OUTPUT "${AMB_FPGA_TIMING_TOPS}" CONTENT "${doc}\n" @ONLY)

  set(common ${AMB_PYTHON} "${AMB_FPGA_TIMING_SCRIPT}" --tops "${AMB_FPGA_TIMING_TOPS}"
             --out "${AMB_FPGA_TIMING_REPORT}" --work "${CMAKE_BINARY_DIR}/fpga_timing")
  add_custom_target(fpga_timing
    COMMAND ${common}
    BYPRODUCTS "${AMB_FPGA_TIMING_REPORT}"
    COMMENT "fpga: synth_ecp5 + nextpnr-ecp5 of every HDL top (ECP5-85 speed 6, 100 MHz)"
    USES_TERMINAL VERBATIM)
  add_custom_target(fpga_timing_full
    COMMAND ${common} --full
    COMMENT "fpga: synth_ecp5 + nextpnr-ecp5 of every HDL top, three placer seeds each"
    USES_TERMINAL VERBATIM)
  add_dependencies(fpga_timing model)
  add_dependencies(fpga_timing_full model)
endfunction()
cmake_language(DEFER CALL amb_fpga_timing_define)
