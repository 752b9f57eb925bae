# anim_zmq: command server (ROUTER), pose stream PUB socket, CURVE keys and the ZAP handler.
add_library(anim_zmq STATIC command_server.cpp pub_socket.cpp pose_sink.cpp security.cpp
            curve_keys.cpp)
add_library(anim::zmq ALIAS anim_zmq)
target_link_libraries(anim_zmq PUBLIC anim::core anim::msgpack cppzmq PRIVATE anim_warnings)
