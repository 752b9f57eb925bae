anim_add_test(test_stream_timeline SANITIZE TSAN SOURCES test_timeline.cpp LIBS anim::stream)
anim_add_test(test_stream_align SANITIZE TSAN SOURCES test_align.cpp LIBS anim::stream)
anim_add_test(test_stream_core SANITIZE TSAN SOURCES test_stream_core.cpp LIBS anim::stream)
anim_add_test(test_periodic_builder SANITIZE TSAN SOURCES test_periodic_builder.cpp LIBS anim::stream)
anim_add_test(test_publisher_stats SANITIZE TSAN SOURCES test_publisher_stats.cpp LIBS anim::stream)
# Own executable: it replaces malloc to count allocations (tests/support/malloc_counter.hpp).
anim_add_test(test_publisher_alloc SOURCES test_publisher_alloc.cpp LIBS anim::stream)
