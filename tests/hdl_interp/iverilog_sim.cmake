# A second simulator for the interpolators: Icarus runs interp_bilinear and interp_quadratic on the
# corner grid and seeded random requests, compared word for word (and in latency) with the C++
# golden models; interp_vectors writes the requests and the golden results.
add_executable(interp_vectors "${CMAKE_CURRENT_LIST_DIR}/interp_vectors.cpp")
target_link_libraries(interp_vectors PRIVATE amb_golden)
target_compile_options(interp_vectors PRIVATE -Wall -Wextra)
add_test(NAME hdl.iverilog.interp_sim
         COMMAND ${AMB_PYTHON} "${CMAKE_CURRENT_LIST_DIR}/iverilog_interp_sim.py"
                 --vectors-tool $<TARGET_FILE:interp_vectors> --tables "${AMB_MODEL_DIR}/interp"
                 --hdl "${CMAKE_SOURCE_DIR}/hdl")
set_tests_properties(hdl.iverilog.interp_sim PROPERTIES LABELS unit TIMEOUT 120
                     ENVIRONMENT "PYTHONDONTWRITEBYTECODE=1")
