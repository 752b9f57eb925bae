#pragma once
// VMC protocol (OSC over UDP) Performer -> Marionette sender: drives VSeeFace, Warudo, VNyan,
// VMagicMirror, EVMC4U (Unity), VMC4UE (Unreal), VMC4B (Blender) live.
//
// Per frame it sends /VMC/Ext/Root/Pos "root" (pose of the avatar root; origin by default),
// /VMC/Ext/Bone/Pos <HumanBodyBones name> p.xyz q.xyzw for every bone (local transforms, Unity
// frame: left-handed, y up, metres; Hips carries the hips position), /VMC/Ext/OK 1 and
// /VMC/Ext/T <seconds since open(), modulo kTimeWrapSeconds>. Bundled (default) into datagrams
// of at most max_datagram bytes, or one datagram per message (bundle = false, for receivers
// without bundle support).
//
// As a transports::Sink it reads OutputFrame::avatar_bone_names / avatar_bone_rotations_xyzw
// (local rotations in the model's right-handed y-up frame) and root_position (the hips), and
// mirrors them to Unity itself: p = (-x, y, z), q = (qx, -qy, -qz, qw) (docs/retarget.md).
#include <array>
#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "transports/sink.hpp"
#include "transports/vmc/osc.hpp"

namespace anim::transports::vmc {

struct VmcSinkConfig {
  std::string host = "127.0.0.1";  // numeric IPv4 or a resolvable name (resolved in open())
  int port = 39539;                // Marionette default
  bool bundle = true;
  std::size_t max_datagram = 1400;  // bytes per UDP datagram (bundles are split to fit)
  bool send_root = true;
  bool send_ok = true;
  bool send_time = true;
  // Local bone offsets (Unity frame, metres) sent as Bone/Pos positions for every bone but Hips.
  // Receivers that apply positions need plausible offsets; empty = built-in humanoid T-pose table.
  std::vector<std::pair<std::string, std::array<float, 3>>> bone_offsets;
  std::size_t max_bones = 64;  // capacity preallocated in open()
  // CLOCK_MONOTONIC-like source of /VMC/Ext/T [ns] (nullptr = std::chrono::steady_clock), so
  // tests can simulate days of uptime.
  std::int64_t (*clock_ns)() = nullptr;
};

// One bone, already in the Unity frame.
struct VmcBone {
  std::string_view name;
  std::array<float, 3> position{0.f, 0.f, 0.f};
  std::array<float, 4> rotation_xyzw{0.f, 0.f, 0.f, 1.f};
};

class VmcSink final : public Sink {
 public:
  explicit VmcSink(VmcSinkConfig config);
  ~VmcSink() override;

  std::string_view name() const override { return name_; }
  Status open() override;
  SendResult send(const OutputFrame& frame) noexcept override;
  SinkStats stats() const override { return counters_.snapshot(); }
  void close() noexcept override;

  // Sends bones given directly in the Unity frame (e.g. from avatar::AvatarRetargeter), with the
  // root pose `root` (nullptr = origin). Same wire output as send().
  SendResult send_unity(std::span<const VmcBone> bones, const VmcBone* root = nullptr) noexcept;

  // Built-in T-pose offsets (Unity frame) used when the config gives none.
  static std::vector<std::pair<std::string, std::array<float, 3>>> default_bone_offsets();

  // /VMC/Ext/T is a float32: seconds since open() as one float step by 15.6 ms after 36 h
  // (coarser than a 50 Hz tick), so the value restarts at 0 every kTimeWrapSeconds, where the
  // float32 spacing stays at most 0.25 ms.
  static constexpr std::int64_t kTimeWrapSeconds = 4096;
  // The /VMC/Ext/T value for `elapsed_ns` since open().
  static float wire_time(std::int64_t elapsed_ns) noexcept;

 private:
  bool append(std::string_view address, const OscArg* args, std::size_t n) noexcept;
  std::int64_t now() const noexcept;
  bool flush() noexcept;

  VmcSinkConfig cfg_;
  std::string name_;
  int fd_ = -1;
  std::array<unsigned char, 16> addr_{};  // sockaddr_in
  std::vector<char> buf_;
  std::size_t used_ = 0;
  bool in_bundle_ = false;
  bool failed_ = false;
  bool dropped_ = false;
  std::int64_t t0_ns_ = 0;
  std::vector<VmcBone> scratch_;
  std::vector<std::array<float, 3>> offsets_by_index_;  // cached for the last names span
  const std::string* cached_names_ = nullptr;
  std::size_t cached_count_ = 0;
  SinkCounters counters_;
};

Result<std::unique_ptr<Sink>> make_vmc_sink(const VmcSinkConfig& config);

}  // namespace anim::transports::vmc
