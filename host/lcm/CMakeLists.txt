# host/lcm: the LCM message types of package amb (types/*.lcm), the one publisher (library amb_lcm,
# the only code that includes LCM headers), the demo publisher, and the bindings others need:
#   build/lcm/cpp/amb/*.hpp     C++ (target amb_types, used by amb_lcm and tests/host_lcm only)
#   build/lcm/python/amb/*.py   Python (target amb_types_python; tests decode logs with them)
#   build/lcm/amb_types.jar     Java (target amb_types_jar; scripts/lcm_spy.sh puts it on lcm-spy's
#                               CLASSPATH so the channels decode instead of showing "?? <hash>")
set(AMB_LCM_TYPE_FILES
    "${CMAKE_CURRENT_SOURCE_DIR}/types/signals_t.lcm"
    "${CMAKE_CURRENT_SOURCE_DIR}/types/counters_t.lcm")
set(AMB_LCM_OUT "${CMAKE_BINARY_DIR}/lcm")
file(MAKE_DIRECTORY "${AMB_LCM_OUT}/cpp" "${AMB_LCM_OUT}/python" "${AMB_LCM_OUT}/java")

# C++ types (header-only).
lcm_wrap_types(CPP_HEADERS amb_lcm_cpp_headers DESTINATION "${AMB_LCM_OUT}/cpp" ${AMB_LCM_TYPE_FILES})
lcm_add_library(amb_types CPP ${amb_lcm_cpp_headers})
target_include_directories(amb_types INTERFACE "${AMB_LCM_OUT}/cpp")

# Python types (package `amb` under build/lcm/python).
lcm_wrap_types(PYTHON_SOURCES amb_lcm_python_sources DESTINATION "${AMB_LCM_OUT}/python" ${AMB_LCM_TYPE_FILES})
add_custom_target(amb_types_python ALL DEPENDS ${amb_lcm_python_sources})

# Java types -> amb_types.jar, compiled against the wheel's lcm.jar.
lcm_wrap_types(JAVA_SOURCES amb_lcm_java_sources DESTINATION "${AMB_LCM_OUT}/java" ${AMB_LCM_TYPE_FILES})
get_target_property(AMB_LCM_JAR lcm-java JAR_FILE)
find_program(AMB_JAVAC javac)
find_program(AMB_JAR jar)
set(AMB_LCM_TYPES_JAR "${AMB_LCM_OUT}/amb_types.jar")
if(AMB_JAVAC AND AMB_JAR AND EXISTS "${AMB_LCM_JAR}")
  set(classes "${AMB_LCM_OUT}/java-classes")
  add_custom_command(
    OUTPUT "${AMB_LCM_TYPES_JAR}"
    COMMAND "${CMAKE_COMMAND}" -E rm -rf "${classes}"
    COMMAND "${CMAKE_COMMAND}" -E make_directory "${classes}"
    COMMAND "${AMB_JAVAC}" -nowarn -encoding UTF-8 -cp "${AMB_LCM_JAR}" -d "${classes}" ${amb_lcm_java_sources}
    COMMAND "${AMB_JAR}" cf "${AMB_LCM_TYPES_JAR}" -C "${classes}" .
    DEPENDS ${amb_lcm_java_sources}
    COMMENT "Compiling the amb LCM types into build/lcm/amb_types.jar (for lcm-spy)")
  add_custom_target(amb_types_jar ALL DEPENDS "${AMB_LCM_TYPES_JAR}")
else()
  # Not part of ALL: building it explicitly says why there is no jar.
  add_custom_target(amb_types_jar
    COMMAND "${CMAKE_COMMAND}" -E echo
            "amb_types_jar: skipped, javac/jar not found (install a JDK: apt-get install -y default-jdk-headless) or no lcm.jar at '${AMB_LCM_JAR}'")
  message(STATUS "host/lcm: no javac/jar: amb_types.jar (lcm-spy decoding) is skipped")
endif()

# The publisher: plain structs in (lcm/signals.h), LCM out. Consumers see no LCM include path.
add_library(amb_lcm STATIC publisher.cpp sample_csv.cpp)
target_include_directories(amb_lcm PUBLIC "${CMAKE_SOURCE_DIR}/host")
# lcm-static, not lcm: Debian's liblcm1 may provide another liblcm.so.1.
target_link_libraries(amb_lcm PRIVATE amb_types lcm-static)
target_compile_options(amb_lcm PRIVATE -Wall -Wextra)

add_executable(lcm_publish_demo lcm_publish_demo.cpp)
target_link_libraries(lcm_publish_demo PRIVATE amb_lcm CLI11::CLI11)
target_compile_options(lcm_publish_demo PRIVATE -Wall -Wextra)
