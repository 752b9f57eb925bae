# anim_labels: the action/style vocabulary (labels <-> captions). Below both the dataset builder,
# which captions clips with it, and the text encoder, which reads commands with it, so text does
# not depend on the data module. Namespace anim::data, as before the move.
add_library(anim_labels STATIC phrases.cpp)
add_library(anim::labels ALIAS anim_labels)
target_link_libraries(anim_labels PUBLIC anim::core PRIVATE anim_warnings)
