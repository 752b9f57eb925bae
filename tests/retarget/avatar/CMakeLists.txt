anim_add_test(test_avatar SOURCES test_avatar.cpp LIBS anim::retarget_avatar LABELS unit)
