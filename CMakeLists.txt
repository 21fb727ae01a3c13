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

enable_testing()
add_subdirectory(firmware)   # target airexo_core (static library of firmware/src)
add_subdirectory(hil_sim)    # airexo-sim (virtual time + real time on a pty)
add_subdirectory(tests/c)    # ctest unit tests of the core
add_subdirectory(tests/sim)  # ctest tests of the simulator against the core
