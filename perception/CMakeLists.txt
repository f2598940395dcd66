# ahead_perception: waypoints and local paths, static map, tracking, SOGM forecasting.
add_library(ahead_perception INTERFACE)
target_link_libraries(ahead_perception INTERFACE ahead_rt)
