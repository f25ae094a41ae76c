# tests/docs: README.md and docs/*.md as tests (docs/testing.md, "The docs as tests").
#   docs.commands  every command block and inline command of the docs, run from the root as
#                  written (Sybil; tests/docs/doc_commands.py), except those marked long (run by
#                  scripts/check_docs.sh --all) or skipped with a reason. Label docs.
#   docs.figures   scripts/update_docs.py --check: every figure the docs quote from a report equals
#                  the report's (it needs build/reports/fpga_timing.json: fixture fpga_timing, and
#                  the sweep gate's reports/sweep/*.gate.json: fixture sweep_gate, and the emulator
#                  gate's reports/emulator/agreement.json: fixture emulator_gate, and the modal
#                  gates' reports/modal/*.gate.json: fixture modal_gate, and hdl_gates.json and
#                  mac_latency.json: fixture hdl_gates).
#   docs.unit      the tester's own parts (directives, figure matching, the update check).
add_test(NAME docs.commands
         COMMAND ${CMAKE_SOURCE_DIR}/scripts/check_docs.sh --build ${CMAKE_BINARY_DIR}
         WORKING_DIRECTORY ${CMAKE_SOURCE_DIR})
set_tests_properties(docs.commands PROPERTIES LABELS docs TIMEOUT 900 RESOURCE_LOCK docs_tree)
add_test(NAME docs.figures
         COMMAND ${CMAKE_SOURCE_DIR}/scripts/update_docs.py --check --build ${CMAKE_BINARY_DIR}
         WORKING_DIRECTORY ${CMAKE_SOURCE_DIR})
set_tests_properties(docs.figures PROPERTIES LABELS docs TIMEOUT 300 FIXTURES_REQUIRED "fpga_timing;sweep_gate;emulator_gate;modal_gate;hdl_gates")
amb_add_pytest(NAME docs.unit FILE tests/docs/test_doc_tools.py LABELS "docs;unit")
