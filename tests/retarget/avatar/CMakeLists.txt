anim_add_test(test_avatar SANITIZE SOURCES test_avatar.cpp LIBS anim::retarget_avatar LABELS unit)
# Own executable: it replaces malloc to count allocations (tests/support/malloc_counter.hpp).
anim_add_test(test_avatar_alloc SOURCES test_avatar_alloc.cpp
              LIBS anim::retarget_avatar anim::vmc LABELS unit)
