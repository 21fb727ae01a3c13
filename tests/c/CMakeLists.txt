# Unit tests of the portable core (plain C executables, ctest). fake_board.c implements
# board.h in memory: scripted Modbus slaves, a settable clock, host link and CAN.
set(AX_VECTORS ${CMAKE_CURRENT_SOURCE_DIR}/../vectors/protocol_v1.txt)
set(AX_UNIT_TESTS test_protocol test_modbus test_config test_encoder_bus test_device test_fuzz)

function(ax_add_tests core suffix)
  add_library(ax_fake_board${suffix} STATIC fake_board.c)
  target_link_libraries(ax_fake_board${suffix} PUBLIC ${core})
  foreach(t ${AX_UNIT_TESTS})
    add_executable(${t}${suffix} ${t}.c)
    target_link_libraries(${t}${suffix} PRIVATE ax_fake_board${suffix} ${core})
    add_test(NAME ${t}${suffix} COMMAND ${t}${suffix})
  endforeach()
  add_executable(test_vectors${suffix} test_vectors.c)
  target_link_libraries(test_vectors${suffix} PRIVATE ${core})
  add_test(NAME vectors${suffix} COMMAND test_vectors${suffix} ${AX_VECTORS})
endfunction()

ax_add_tests(airexo_core "")

# The vectors' generator (not a test: its output is frozen in tests/vectors/).
add_executable(gen_vectors gen_vectors.c)
target_link_libraries(gen_vectors PRIVATE airexo_core)

# The core must not allocate or print: no malloc family or stdio among its undefined symbols.
find_program(AX_NM NAMES nm llvm-nm)
if(AX_NM)
  add_test(NAME core_no_malloc_no_stdio
           COMMAND ${CMAKE_COMMAND} -DNM=${AX_NM} -DLIB=$<TARGET_FILE:airexo_core>
                   -P ${CMAKE_CURRENT_SOURCE_DIR}/check_symbols.cmake)
endif()

# Second variant: core + tests again under AddressSanitizer and UBSan (cheap: a few files).
include(CheckCSourceCompiles)
set(CMAKE_REQUIRED_FLAGS "-fsanitize=address,undefined")
set(CMAKE_REQUIRED_LINK_OPTIONS "-fsanitize=address,undefined")
check_c_source_compiles("int main(void){return 0;}" AX_HAVE_SANITIZERS)
unset(CMAKE_REQUIRED_FLAGS)
unset(CMAKE_REQUIRED_LINK_OPTIONS)
if(AX_HAVE_SANITIZERS)
  get_target_property(_core_src airexo_core SOURCES)
  add_library(airexo_core_san STATIC ${_core_src})
  target_include_directories(airexo_core_san PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/../../firmware/src)
  set(_san -fsanitize=address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer)
  target_compile_options(airexo_core_san PUBLIC ${_san})
  target_link_options(airexo_core_san PUBLIC ${_san})
  ax_add_tests(airexo_core_san "_san")
endif()
