# anim_data: Bandai corpus import, splits, dataset cache (captions from runtime/labels).
add_library(anim_data STATIC splits.cpp cache_format.cpp dataset_load.cpp
                             dataset_build.cpp bandai.cpp)
add_library(anim::data ALIAS anim_data)
target_link_libraries(anim_data PUBLIC anim::labels anim::skeleton anim::core Threads::Threads
                      PRIVATE anim_warnings nlohmann_json::nlohmann_json)
