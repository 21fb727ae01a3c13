# Firmware-in-the-loop simulator. airexo_sim_world: the encoder-slave world (motion script,
# Modbus slaves, fault injector) with no board code, reused by hil_sim/qemu/. airexo_sim:
# the native board port + run loops, linked with the real core into airexo-sim and tests.
add_library(airexo_sim_world STATIC motion.c faults.c encoder_sim.c)
target_include_directories(airexo_sim_world PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(airexo_sim_world PUBLIC airexo_core m)

add_library(airexo_sim STATIC sim.c realtime.c)
target_link_libraries(airexo_sim PUBLIC airexo_sim_world airexo_core)

add_executable(airexo-sim main.c)
target_link_libraries(airexo-sim PRIVATE airexo_sim)

# QEMU bridge (owned by the STM32 port; it reuses airexo_sim_world).
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/qemu/CMakeLists.txt)
  add_subdirectory(qemu)
endif()
