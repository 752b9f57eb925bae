# anim_foxglove: the Foxglove WebSocket (foxglove.websocket.v1) viewer of motiond. Torch-free.
# Boost.Beast (header-only in Debian's libboost-dev) is confined to server.cpp.
find_package(Boost 1.74 REQUIRED)
file(READ ${CMAKE_CURRENT_SOURCE_DIR}/schemas/foxglove.SceneUpdate.json SCENE_UPDATE_JSON)
file(READ ${CMAKE_CURRENT_SOURCE_DIR}/schemas/foxglove.FrameTransforms.json FRAME_TRANSFORMS_JSON)
configure_file(schemas.cpp.in ${CMAKE_CURRENT_BINARY_DIR}/schemas.cpp @ONLY)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS
             schemas/foxglove.SceneUpdate.json schemas/foxglove.FrameTransforms.json)

# The op parser and encoders alone (unit tests, fuzzer): no sockets.
add_library(anim_foxglove_protocol STATIC protocol.cpp scene.cpp)
add_library(anim::foxglove_protocol ALIAS anim_foxglove_protocol)
target_link_libraries(anim_foxglove_protocol PUBLIC anim::core nlohmann_json::nlohmann_json
                      PRIVATE anim_warnings)

add_library(anim_foxglove STATIC server.cpp viewer.cpp ${CMAKE_CURRENT_BINARY_DIR}/schemas.cpp)
add_library(anim::foxglove ALIAS anim_foxglove)
target_link_libraries(anim_foxglove PUBLIC anim_foxglove_protocol Boost::headers Threads::Threads
                      PRIVATE anim_warnings)
# No Beast/Asio configuration macros here: every TU that includes Beast (the tests' client too)
# must see the same ones, or the linker mixes incompatible instantiations.
