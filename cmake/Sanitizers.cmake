# AMB_SANITIZE: sanitizers for every C and C++ target of this build tree, as a -fsanitize= list
# (e.g. "address,undefined"); empty (the default) for none. scripts/sanitize.sh configures a second
# tree, build-asan/, with -DAMB_SANITIZE=address,undefined and RelWithDebInfo, and runs its C++
# unit tests there. The flags apply to everything compiled, Verilator's runtime and the Verilated
# models included (they are sources of ordinary targets).
set(AMB_SANITIZE "" CACHE STRING "Sanitizers for all C/C++ targets, e.g. address,undefined (scripts/sanitize.sh)")

if(AMB_SANITIZE)
  string(REPLACE "," ";" amb_sanitizers "${AMB_SANITIZE}")
  foreach(sanitizer IN LISTS amb_sanitizers)
    if(NOT sanitizer MATCHES "^(address|undefined|leak|thread)$")
      message(FATAL_ERROR "AMB_SANITIZE=${AMB_SANITIZE}: '${sanitizer}' is not one of address, undefined, leak, "
                          "thread (give a comma-separated list, e.g. -DAMB_SANITIZE=address,undefined)")
    endif()
  endforeach()
  if("address" IN_LIST amb_sanitizers AND "thread" IN_LIST amb_sanitizers)
    message(FATAL_ERROR "AMB_SANITIZE=${AMB_SANITIZE}: address and thread cannot be combined (two build trees)")
  endif()
  # Frame pointers for readable stacks; UB stops the test at the first finding instead of printing
  # and going on (a report nobody reads is no test).
  set(amb_sanitize_flags "-fsanitize=${AMB_SANITIZE}" -fno-omit-frame-pointer)
  if("undefined" IN_LIST amb_sanitizers)
    list(APPEND amb_sanitize_flags -fno-sanitize-recover=undefined)
  endif()
  add_compile_options(${amb_sanitize_flags})
  add_link_options("-fsanitize=${AMB_SANITIZE}")
  message(STATUS "Sanitizers: ${AMB_SANITIZE} (${amb_sanitize_flags})")

  # Two waivers for code that is not ours, each one check on the sources it concerns, applied once
  # every directory has been read (scripts/sanitize.sh found both; docs/guarantees.md,
  # "Sanitizers, in CI"):
  # - Verilator's tracing. Its FST writer (verilated_fst_c.cpp includes gtkwave's fstapi.c) is C
  #   with deliberate UB: uint32_t stores at unaligned addresses on x86 (FST_DO_MISALIGNED_OPS),
  #   left shifts of negative values (fstapi.c:1663): no UB checks on that file (ASan stays on).
  #   The change detection that Verilator 5.006 inlines into a model's generated trace files
  #   (*__Trace__*.cpp; verilated_trace.h chgQData) loads a 64-bit value through a uint32_t* at
  #   4-byte alignment: -fno-sanitize=alignment on those files. A model's evaluation (every other
  #   generated file) is checked in full.
  # - GCC 12's -fsanitize=vptr miscompiles a call through a pointer to member function of a member
  #   of a polymorphic object, `(s->handler->*s->method)(...)`: it segfaults in a 10-line program
  #   without LCM. LCM's C++ binding (lcm-cpp-impl.hpp) makes exactly that call in every
  #   subscription callback, so with GCC targets that link LCM get -fno-sanitize=vptr (the rest
  #   of -fsanitize=undefined and ASan stay on for them). Clang (scripts/sanitize.sh's default)
  #   compiles that call correctly and keeps the vptr check everywhere.
  function(amb_sanitize_waivers dir)
    get_property(targets DIRECTORY "${dir}" PROPERTY BUILDSYSTEM_TARGETS)
    foreach(target IN LISTS targets)
      get_target_property(type ${target} TYPE)
      if(type STREQUAL "INTERFACE_LIBRARY" OR type STREQUAL "UTILITY")
        continue()
      endif()
      get_target_property(sources ${target} SOURCES)
      foreach(source IN LISTS sources)
        if(source MATCHES "verilated_fst_c\\.cpp$")
          set_property(SOURCE "${source}" TARGET_DIRECTORY ${target} APPEND PROPERTY COMPILE_OPTIONS
                       -fno-sanitize=undefined)
        elseif(source MATCHES "__Trace__[^/]*\\.cpp$")
          set_property(SOURCE "${source}" TARGET_DIRECTORY ${target} APPEND PROPERTY COMPILE_OPTIONS
                       -fno-sanitize=alignment)
        endif()
      endforeach()
      get_target_property(links ${target} LINK_LIBRARIES)
      if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU" AND links AND ("lcm-static" IN_LIST links OR "lcm" IN_LIST links))
        set_property(TARGET ${target} APPEND PROPERTY COMPILE_OPTIONS -fno-sanitize=vptr)
      endif()
    endforeach()
    get_property(subdirs DIRECTORY "${dir}" PROPERTY SUBDIRECTORIES)
    foreach(sub IN LISTS subdirs)
      amb_sanitize_waivers("${sub}")
    endforeach()
  endfunction()
  if("undefined" IN_LIST amb_sanitizers)
    cmake_language(DEFER DIRECTORY "${CMAKE_SOURCE_DIR}" CALL amb_sanitize_waivers "${CMAKE_SOURCE_DIR}")
  endif()
endif()
