# ahead_hal: hardware interfaces (Clock, Sensors, Base, Mission) and real backends.
find_package(OpenCV REQUIRED COMPONENTS core)
add_library(ahead_hal INTERFACE)
target_link_libraries(ahead_hal INTERFACE ahead_rt opencv_core)
target_include_directories(ahead_hal SYSTEM INTERFACE ${OpenCV_INCLUDE_DIRS})

# ahead_can_base: the robot base's CAN protocol (pure codec) and the base driver that
# implements hal::Base over any hal::CanBus. agilex_base.dbc describes the same frames.
add_library(ahead_can_base STATIC agilex_protocol.cpp can_base.cpp)
target_link_libraries(ahead_can_base PUBLIC ahead_hal PRIVATE ahead_warnings)

# ahead_can: the CAN transports behind hal::CanBus (hal/can.hpp): SocketCAN, CAN over
# UDP in cannelloni's format, the in-process loopback pair, the spec parser, and the
# candump-format recorder.
add_library(ahead_can STATIC
  can_detail.cpp
  can_open.cpp
  can_udp.cpp
  candump_log.cpp
  socketcan.cpp)
target_link_libraries(ahead_can PUBLIC ahead_rt Threads::Threads PRIVATE ahead_warnings)
