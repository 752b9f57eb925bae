# anim_zmq: command server (ROUTER) and pose stream PUB socket.
add_library(anim_zmq STATIC command_server.cpp pub_socket.cpp pose_sink.cpp)
add_library(anim::zmq ALIAS anim_zmq)
target_link_libraries(anim_zmq PUBLIC anim::core anim::msgpack cppzmq PRIVATE anim_warnings)
