anim_add_test(test_engine_runtime SOURCES test_runtime.cpp LIBS anim::engine)
anim_add_test(test_engine_robot_path SOURCES test_robot_path_config.cpp test_robot_path_start.cpp
              LIBS anim::engine anim::can anim::safety LABELS unit)
anim_add_test(test_reload_diff SOURCES test_reload_diff.cpp LIBS anim::engine)
anim_add_test(test_model_generator SOURCES test_model_generator.cpp LIBS anim::engine anim::generate
              anim::skeleton)
anim_add_test(test_engine_security SOURCES test_security_config.cpp LIBS anim::engine)
# Own executable: it replaces malloc to count allocations (tests/support/malloc_counter.hpp).
anim_add_test(test_runtime_update_alloc SOURCES test_runtime_update_alloc.cpp
              LIBS anim::engine anim::can)
