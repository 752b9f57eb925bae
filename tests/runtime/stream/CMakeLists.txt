anim_add_test(test_stream_timeline SOURCES test_timeline.cpp LIBS anim::stream)
anim_add_test(test_stream_align SOURCES test_align.cpp LIBS anim::stream)
anim_add_test(test_stream_core SOURCES test_stream_core.cpp LIBS anim::stream)
