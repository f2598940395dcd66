# ahead_hal: hardware interfaces (Clock, Sensors, Base, CanBus) and real backends.
add_library(ahead_hal INTERFACE)
target_link_libraries(ahead_hal INTERFACE ahead_rt)
