anim_add_test(test_bundle SOURCES test_bundle.cpp LIBS anim::generate anim::text LABELS unit)
anim_add_test(test_jump_guard SANITIZE SOURCES test_jump_guard.cpp LIBS anim::jump_guard anim::data LABELS unit)
anim_add_test(test_decode_key SOURCES test_decode_key.cpp LIBS anim::decode_key LABELS unit)
