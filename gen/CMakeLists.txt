# The model generator runs as a custom command: editing a config or a generator file
# regenerates build/model/ (and everything built from it).
file(GLOB AMB_GEN_SOURCES CONFIGURE_DEPENDS "${CMAKE_SOURCE_DIR}/gen/*.py")
file(GLOB AMB_CONFIGS CONFIGURE_DEPENDS "${CMAKE_SOURCE_DIR}/config/*.toml")
set(AMB_MODEL_MANIFEST "${AMB_MODEL_DIR}/manifest.json" PARENT_SCOPE)
add_custom_command(
  OUTPUT "${AMB_MODEL_DIR}/manifest.json"
  COMMAND ${CMAKE_COMMAND} -E env PYTHONDONTWRITEBYTECODE=1 MPLBACKEND=Agg
          ${AMB_PYTHON} -m gen build --out "${AMB_MODEL_DIR}"
  DEPENDS ${AMB_GEN_SOURCES} ${AMB_CONFIGS}
  WORKING_DIRECTORY "${CMAKE_SOURCE_DIR}"
  COMMENT "gen: generating the model artefacts in build/model"
  VERBATIM)
add_custom_target(model ALL DEPENDS "${AMB_MODEL_DIR}/manifest.json")
