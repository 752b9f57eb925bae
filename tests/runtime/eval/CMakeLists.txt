anim_add_test(test_jerk SANITIZE SOURCES test_jerk.cpp LIBS anim::eval_metrics anim::core)
anim_add_test(test_stats SANITIZE SOURCES test_stats.cpp LIBS anim::eval_metrics)
if(TARGET anim::eval)
  # Evaluator, protocol and the quick report on the real dataset + default model (skips when absent).
  anim_add_test(test_eval_protocol SOURCES test_eval_protocol.cpp LIBS anim::eval anim::data LABELS unit)
  anim_add_test(test_eval_quick SOURCES test_eval_quick.cpp LIBS anim::eval anim::data LABELS integration)
endif()
