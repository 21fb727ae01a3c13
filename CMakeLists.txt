# Native build: the portable firmware core, the firmware-in-the-loop simulator and the
# C unit tests (ctest). The ARM image has its own build in firmware/ (make -C firmware).
cmake_minimum_required(VERSION 3.20)
project(airexo C)

set(CMAKE_C_STANDARD 11)
set(CMAKE_C_STANDARD_REQUIRED ON)
set(CMAKE_C_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE RelWithDebInfo)
endif()
add_compile_options(-Wall -Wextra -Werror)

# Everything under AddressSanitizer + UBSan, any error fatal (make asan-test: build/asan).
option(AIREXO_SANITIZE "Build with -fsanitize=address,undefined" OFF)
if(AIREXO_SANITIZE)
  set(AIREXO_SANITIZE_FLAGS -fsanitize=address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer)
  add_compile_options(${AIREXO_SANITIZE_FLAGS})
  add_link_options(${AIREXO_SANITIZE_FLAGS})
endif()

enable_testing()
add_subdirectory(firmware)   # target airexo_core (static library of firmware/src)
add_subdirectory(hil_sim)    # airexo-sim (virtual time + real time on a pty)
add_subdirectory(tests/c)    # ctest unit tests of the core
add_subdirectory(tests/sim)  # ctest tests of the simulator against the core
add_subdirectory(tests/fuzz) # fuzz targets' regressions replayed without libFuzzer (make fuzz: mk/fuzz.mk)
