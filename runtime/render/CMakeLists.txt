# anim_render: PNG (libpng) and GIF (giflib) output plus the drawing used by `motion render`
# and the evaluation report. No torch.
find_path(GIF_INCLUDE_DIR gif_lib.h REQUIRED)
find_library(GIF_LIBRARY gif REQUIRED)
add_library(anim_render STATIC image.cpp font.cpp png.cpp gif.cpp sheet.cpp plot.cpp)
add_library(anim::render ALIAS anim_render)
target_include_directories(anim_render PRIVATE ${GIF_INCLUDE_DIR})
target_link_libraries(anim_render PUBLIC anim::core anim::metrics PRIVATE PkgConfig::PNG ${GIF_LIBRARY} anim_warnings)
