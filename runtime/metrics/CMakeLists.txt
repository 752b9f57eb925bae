# anim_metrics: torch-free jerk metrics (PJ, AUJ, j_avg) of a joints sequence. Below both the
# renderer (plots) and the evaluation (reports), so neither depends on the other for them.
add_library(anim_metrics STATIC jerk.cpp)
add_library(anim::metrics ALIAS anim_metrics)
target_link_libraries(anim_metrics PUBLIC anim::core PRIVATE anim_warnings)
