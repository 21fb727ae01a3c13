# Simulator tests (ctest): virtual-time runs of the real core on the simulated board.
foreach(t test_sim_clean test_sim_faults test_sim_determinism test_sim_config test_encoder_sim
        test_sim_soak test_sim_snapshots)
  add_executable(${t} ${t}.c)
  target_link_libraries(${t} PRIVATE airexo_sim)
  add_test(NAME sim.${t} COMMAND ${t})
  set_tests_properties(sim.${t} PROPERTIES TIMEOUT 120)
endforeach()

add_executable(test_sim_realtime test_sim_realtime.c)
target_link_libraries(test_sim_realtime PRIVATE airexo_core)
add_test(NAME sim.test_sim_realtime COMMAND test_sim_realtime $<TARGET_FILE:airexo-sim>)
set_tests_properties(sim.test_sim_realtime PROPERTIES TIMEOUT 60)

# The command line refuses bad options with one line naming the option, exit 2.
add_test(NAME sim.cli_bad_option COMMAND test_sim_cli $<TARGET_FILE:airexo-sim>)
add_executable(test_sim_cli test_sim_cli.c)
set_tests_properties(sim.cli_bad_option PROPERTIES TIMEOUT 60)
