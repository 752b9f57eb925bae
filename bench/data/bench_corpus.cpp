// Parse + forward kinematics of every BVH file under a folder (the extracted Bandai corpus).
// Usage: bench_data_corpus EXTRACTED_DIR [THREADS]   (files are read into memory first, so the
// figure is parser + FK throughput, not disk speed)
#include <atomic>
#include <chrono>
#include <cstdio>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <sstream>
#include <thread>
#include <vector>

#include "runtime/skeleton/bvh.hpp"
#include "runtime/skeleton/fk.hpp"

namespace fs = std::filesystem;

int main(int argc, char** argv) {
  if (argc < 2) {
    std::cerr << "usage: bench_data_corpus EXTRACTED_DIR [THREADS]\n";
    return 2;
  }
  const int threads = argc > 2 ? std::stoi(argv[2]) : 1;
  std::vector<fs::path> files;
  for (const auto& e : fs::recursive_directory_iterator(argv[1])) {
    if (e.path().extension() == ".bvh") files.push_back(e.path());
  }
  std::vector<std::string> texts(files.size());
  size_t bytes = 0;
  for (size_t i = 0; i < files.size(); ++i) {
    std::ifstream in(files[i], std::ios::binary);
    std::stringstream ss;
    ss << in.rdbuf();
    texts[i] = ss.str();
    bytes += texts[i].size();
  }
  std::atomic<size_t> next{0};
  std::atomic<int64_t> frames{0};
  std::atomic<int> failures{0};
  double parse_s = 0;
  const auto t0 = std::chrono::steady_clock::now();
  const std::clock_t c0 = std::clock();  // process CPU time: meaningful on a shared, loaded machine
  auto work = [&] {
    while (true) {
      const size_t i = next.fetch_add(1);
      if (i >= texts.size()) return;
      auto m = anim::skeleton::parse_bvh(texts[i], files[i].string(), 0.01);
      if (!m) {
        std::cerr << m.message() << "\n";
        ++failures;
        continue;
      }
      const auto p = anim::skeleton::world_positions(*m);
      if (!p.empty() && !(p[0] == p[0])) ++failures;  // keep FK from being optimised away
      frames += m->frames;
    }
  };
  std::vector<std::thread> pool;
  for (int t = 0; t < threads; ++t) pool.emplace_back(work);
  for (auto& t : pool) t.join();
  parse_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  const double cpu_s = static_cast<double>(std::clock() - c0) / CLOCKS_PER_SEC;
  std::printf("files %zu, failures %d, %.1f MB, %lld frames\n", files.size(), failures.load(),
              static_cast<double>(bytes) / 1e6, static_cast<long long>(frames.load()));
  std::printf("parse+FK: %.2f s with %d thread(s): %.1f MB/s, %.0f frames/s\n", parse_s, threads,
              static_cast<double>(bytes) / 1e6 / parse_s,
              static_cast<double>(frames.load()) / parse_s);
  std::printf("parse+FK CPU time: %.2f s: %.1f MB per CPU-second, %.0f frames per CPU-second\n",
              cpu_s, static_cast<double>(bytes) / 1e6 / cpu_s,
              static_cast<double>(frames.load()) / cpu_s);
  return failures.load() == 0 ? 0 : 1;
}
