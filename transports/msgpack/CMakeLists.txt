# anim_msgpack: pure codecs for the command channel and the pose stream (no sockets).
add_library(anim_msgpack STATIC value.cpp command_codec.cpp frame_codec.cpp joints_codec.cpp status_codec.cpp)
add_library(anim::msgpack ALIAS anim_msgpack)
target_link_libraries(anim_msgpack PUBLIC anim::core msgpackc-cxx PRIVATE anim_warnings)
