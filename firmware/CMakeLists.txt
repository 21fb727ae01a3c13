# Portable firmware core: static library airexo_core (firmware/src/*.c), no board code.
# The native build links it into the simulator and the tests; ports compile the same sources.
file(GLOB AIREXO_CORE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.c)
add_library(airexo_core STATIC ${AIREXO_CORE_SOURCES})
target_include_directories(airexo_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/src)

# Build id for DEVICE_INFO (12 characters on the wire): short hash, '+' when the tree is dirty.
# Taken at configure time; re-run cmake to refresh it.
find_package(Git QUIET)
if(GIT_FOUND)
  execute_process(COMMAND ${GIT_EXECUTABLE} describe --always --dirty=+ --abbrev=8
                  WORKING_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR}
                  OUTPUT_VARIABLE AIREXO_BUILD_ID OUTPUT_STRIP_TRAILING_WHITESPACE
                  ERROR_QUIET RESULT_VARIABLE _git_rc)
  if(_git_rc EQUAL 0 AND AIREXO_BUILD_ID)
    string(SUBSTRING "${AIREXO_BUILD_ID}" 0 12 AIREXO_BUILD_ID)
    target_compile_definitions(airexo_core PRIVATE DEVICE_BUILD_ID="${AIREXO_BUILD_ID}")
  endif()
endif()
