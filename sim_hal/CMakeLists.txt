# ahead_sim_hal: the simulated HAL (worlds, people, RGB-D, base plant, sim clock).
add_library(ahead_sim_hal INTERFACE)
target_link_libraries(ahead_sim_hal INTERFACE ahead_hal)
