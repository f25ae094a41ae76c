# A second simulator for the controller: Icarus runs amb_controller in the builds of the Verilated
# suites (sum of areas on one lane for every variant, the 2nd-order surfaces for the compensated
# ones, four lanes for every variant) and every DAC write, clock counter and saturation / clamp /
# missing counter must equal the golden controller's; controller_vectors writes the stimulus and
# the golden answer. Icarus is slow on this design (~4-10 k clocks/s here), so a kind of build is
# split in shards (--shard I/N), each entry well under a minute.
add_executable(controller_vectors "${CMAKE_CURRENT_LIST_DIR}/controller_vectors.cpp")
target_link_libraries(controller_vectors PRIVATE amb_golden nlohmann_json::nlohmann_json)
target_compile_options(controller_vectors PRIVATE -Wall -Wextra)
foreach(entry lanes1:0:2 lanes1:1:2 quadratic:0:1 lanes4:0:2 lanes4:1:2)
  string(REPLACE ":" ";" parts "${entry}")
  list(GET parts 0 kind)
  list(GET parts 1 shard)
  list(GET parts 2 shards)
  set(name hdl.iverilog.controller_sim.${kind})
  if(shards GREATER 1)
    set(name ${name}.${shard})
  endif()
  add_test(NAME ${name}
           COMMAND ${AMB_PYTHON} "${CMAKE_CURRENT_LIST_DIR}/iverilog_controller_sim.py"
                   --vectors-tool $<TARGET_FILE:controller_vectors> --model "${AMB_MODEL_DIR}"
                   --hdl "${CMAKE_SOURCE_DIR}/hdl" --kind ${kind} --shard ${shard}/${shards})
  set_tests_properties(${name} PROPERTIES LABELS unit TIMEOUT 180 ENVIRONMENT "PYTHONDONTWRITEBYTECODE=1")
endforeach()
