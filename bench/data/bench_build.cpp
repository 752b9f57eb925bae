// Dataset build wall time (same code path as `motion dataset build`).
// Usage: bench_data_build OUT_DIR [DATA_DIR] [THREADS]
#include <chrono>
#include <cstdio>
#include <iostream>
#include <string>

#include "runtime/data/dataset.hpp"

int main(int argc, char** argv) {
  if (argc < 2) {
    std::cerr << "usage: bench_data_build OUT_DIR [DATA_DIR] [THREADS]\n";
    return 2;
  }
  anim::data::BuildOptions o;
  o.out_dir = argv[1];
  o.data_dir = argc > 2 ? argv[2] : std::string(ANIM_SHARED_DIR) + "/data/bandai-namco";
  if (argc > 3) o.threads = std::stoi(argv[3]);
  const auto t0 = std::chrono::steady_clock::now();
  const anim::Status s = anim::data::build_dataset(o, std::cout);
  const double sec = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  if (!s) {
    std::cerr << "bench_data_build: " << s.message() << "\n";
    return 1;
  }
  std::printf("dataset build wall time: %.1f s (threads %d)\n", sec, o.threads);
  const auto t1 = std::chrono::steady_clock::now();
  auto ds = anim::data::MotionDataset::load(o.out_dir);
  const double load = std::chrono::duration<double>(std::chrono::steady_clock::now() - t1).count();
  if (!ds) {
    std::cerr << "bench_data_build: load: " << ds.message() << "\n";
    return 1;
  }
  std::printf("dataset load: %.3f s (%zu clips, %lld rows)\n", load, ds->clips().size(),
              static_cast<long long>(ds->total_frames()));
  return 0;
}
