# model first: it owns the LibTorch precompiled header that the other torch modules reuse, and
# REUSE_FROM needs its target to exist already.
add_subdirectory(model)
anim_add_all_subdirectories(model)
