# anim_foxglove: the Foxglove WebSocket (foxglove.websocket.v1) viewer of motiond. Torch-free.
# Boost.Beast (header-only in Debian's libboost-dev) is confined to server.cpp.
find_package(Boost 1.74 REQUIRED)

# The op parser and encoders alone (unit tests, fuzzer): no sockets.
add_library(anim_foxglove_protocol STATIC protocol.cpp scene.cpp http_api.cpp)
add_library(anim::foxglove_protocol ALIAS anim_foxglove_protocol)
target_link_libraries(anim_foxglove_protocol PUBLIC anim::core nlohmann_json::nlohmann_json
                      PRIVATE anim::msgpack anim_warnings)

# The viewer page (web/: npm + esbuild at build time); sets ANIM_VIEWER_WEB_DIR when it can.
add_subdirectory(web)

add_library(anim_foxglove STATIC server.cpp viewer.cpp schemas.cpp robot_frames.cpp)
add_library(anim::foxglove ALIAS anim_foxglove)
# retarget/robot: the URDF model and its forward kinematics for the robot channels.
target_link_libraries(anim_foxglove PUBLIC anim_foxglove_protocol anim::retarget_robot Boost::headers
                      Threads::Threads PRIVATE anim_warnings)
if(ANIM_VIEWER_WEB_DIR)
  target_compile_definitions(anim_foxglove PRIVATE ANIM_VIEWER_WEB_DIR="${ANIM_VIEWER_WEB_DIR}")
endif()
# No Beast/Asio configuration macros here: every TU that includes Beast (the tests' client too)
# must see the same ones, or the linker mixes incompatible instantiations.
