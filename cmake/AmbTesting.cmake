# amb_add_pytest(NAME n FILE tests/x.py [MARK m] LABELS l...)
# One ctest entry running one pytest file (optionally one marker) with the project venv.
# -s keeps every gate's "paper / ours / margin" line in the ctest log.
function(amb_add_pytest)
  cmake_parse_arguments(T "" "NAME;FILE;MARK" "LABELS;DEPENDS_FIXTURES" ${ARGN})
  set(args -m pytest -q -s -p no:cacheprovider "${CMAKE_SOURCE_DIR}/${T_FILE}")
  if(T_MARK)
    list(APPEND args -m "${T_MARK}")
  endif()
  add_test(NAME ${T_NAME} COMMAND ${AMB_PYTHON} ${args} WORKING_DIRECTORY ${CMAKE_SOURCE_DIR})
  set_tests_properties(${T_NAME} PROPERTIES LABELS "${T_LABELS}"
    ENVIRONMENT "AMB_MODEL_DIR=${AMB_MODEL_DIR};AMB_REPORT_DIR=${AMB_REPORT_DIR};PYTHONDONTWRITEBYTECODE=1;MPLBACKEND=Agg")
  if(T_DEPENDS_FIXTURES)
    set_tests_properties(${T_NAME} PROPERTIES FIXTURES_REQUIRED "${T_DEPENDS_FIXTURES}")
  endif()
endfunction()
