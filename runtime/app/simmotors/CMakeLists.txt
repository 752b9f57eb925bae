# simmotors: simulated MIT-protocol actuators on a (simulated or SocketCAN) bus.
add_executable(simmotors main.cpp)
target_link_libraries(simmotors PRIVATE anim::can CLI11::CLI11 anim_warnings)
