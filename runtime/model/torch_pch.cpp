// Translation unit of anim_torch_pch: the target exists only to own LibTorch's precompiled
// header (see CMakeLists.txt), so it compiles nothing of its own.
