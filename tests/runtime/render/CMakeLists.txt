find_library(ANIM_TEST_GIF_LIBRARY gif REQUIRED)
anim_add_test(test_render SANITIZE SOURCES test_render.cpp LIBS anim::render ${ANIM_TEST_GIF_LIBRARY})
