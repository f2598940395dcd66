# ahead_hal: hardware interfaces (Clock, Sensors, Base, Mission) and real backends.
find_package(OpenCV REQUIRED COMPONENTS core)
add_library(ahead_hal INTERFACE)
target_link_libraries(ahead_hal INTERFACE ahead_rt opencv_core)
target_include_directories(ahead_hal SYSTEM INTERFACE ${OpenCV_INCLUDE_DIRS})
