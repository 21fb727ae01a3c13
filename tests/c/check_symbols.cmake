# Fails if the core library needs an allocator or stdio (the firmware has neither).
execute_process(COMMAND ${NM} -u ${LIB} OUTPUT_VARIABLE syms RESULT_VARIABLE rc)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "nm failed on ${LIB}")
endif()
string(REGEX MATCHALL "[ \t](malloc|calloc|realloc|free|aligned_alloc|printf|sprintf|snprintf|vsnprintf|puts|fputs|fprintf|fwrite)\n" bad "${syms}\n")
if(bad)
  message(FATAL_ERROR "airexo_core uses forbidden functions:${bad}")
endif()
# The core copies with memcpy: if nm did not list it, the output was not read right.
if(NOT syms MATCHES "memcpy")
  message(FATAL_ERROR "nm -u ${LIB} did not list memcpy: cannot check its symbols")
endif()
message(STATUS "airexo_core undefined symbols checked, none forbidden")
