#include "transports/vmc/vmc_sink.hpp"

#include <arpa/inet.h>
#include <netdb.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstring>

#include "transports/vmc/osc.hpp"

namespace anim::transports::vmc {
namespace {

std::int64_t now_ns() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(
             std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

constexpr std::string_view kRootPos = "/VMC/Ext/Root/Pos";
constexpr std::string_view kBonePos = "/VMC/Ext/Bone/Pos";

}  // namespace

VmcSink::VmcSink(VmcSinkConfig config) : cfg_(std::move(config)) {
  name_ = "vmc:" + cfg_.host + ":" + std::to_string(cfg_.port);
  if (cfg_.bone_offsets.empty()) cfg_.bone_offsets = default_bone_offsets();
}

VmcSink::~VmcSink() { close(); }

std::vector<std::pair<std::string, std::array<float, 3>>> VmcSink::default_bone_offsets() {
  // A ~1.7 m humanoid in T-pose, Unity frame (x = avatar's right, y up, z forward), each bone's
  // offset from its parent bone (VRM hierarchy: Hips > Spine > Chest > Neck > Head, Chest >
  // Shoulder > UpperArm > LowerArm > Hand, Hips > UpperLeg > LowerLeg > Foot > Toes).
  return {{"Spine", {0.f, 0.10f, 0.f}},          {"Chest", {0.f, 0.15f, 0.f}},
          {"UpperChest", {0.f, 0.10f, 0.f}},     {"Neck", {0.f, 0.20f, 0.f}},
          {"Head", {0.f, 0.10f, 0.f}},           {"LeftShoulder", {-0.05f, 0.15f, 0.f}},
          {"LeftUpperArm", {-0.10f, 0.f, 0.f}},  {"LeftLowerArm", {-0.25f, 0.f, 0.f}},
          {"LeftHand", {-0.22f, 0.f, 0.f}},      {"RightShoulder", {0.05f, 0.15f, 0.f}},
          {"RightUpperArm", {0.10f, 0.f, 0.f}},  {"RightLowerArm", {0.25f, 0.f, 0.f}},
          {"RightHand", {0.22f, 0.f, 0.f}},      {"LeftUpperLeg", {-0.08f, -0.05f, 0.f}},
          {"LeftLowerLeg", {0.f, -0.42f, 0.f}},  {"LeftFoot", {0.f, -0.40f, 0.f}},
          {"LeftToes", {0.f, -0.04f, 0.12f}},    {"RightUpperLeg", {0.08f, -0.05f, 0.f}},
          {"RightLowerLeg", {0.f, -0.42f, 0.f}}, {"RightFoot", {0.f, -0.40f, 0.f}},
          {"RightToes", {0.f, -0.04f, 0.12f}}};
}

Status VmcSink::open() {
  close();
  if (cfg_.port <= 0 || cfg_.port > 65535)
    return error(Errc::kInvalidArgument, name_ + ": port must be 1..65535");
  if (cfg_.max_datagram < 128 || cfg_.max_datagram > 65507)
    return error(Errc::kInvalidArgument, name_ + ": max_datagram must be 128..65507 bytes");
  sockaddr_in sa{};
  sa.sin_family = AF_INET;
  sa.sin_port = htons(static_cast<uint16_t>(cfg_.port));
  if (inet_pton(AF_INET, cfg_.host.c_str(), &sa.sin_addr) != 1) {
    addrinfo hints{};
    hints.ai_family = AF_INET;
    hints.ai_socktype = SOCK_DGRAM;
    addrinfo* res = nullptr;
    const int rc = getaddrinfo(cfg_.host.c_str(), nullptr, &hints, &res);
    if (rc != 0 || !res)
      return error(Errc::kInvalidArgument,
                   name_ + ": cannot resolve host '" + cfg_.host + "': " + gai_strerror(rc));
    sa.sin_addr = reinterpret_cast<sockaddr_in*>(res->ai_addr)->sin_addr;
    freeaddrinfo(res);
  }
  std::memcpy(addr_.data(), &sa, sizeof sa);
  // Unconnected UDP: a receiver that is not running yet must not turn into ECONNREFUSED errors.
  fd_ = ::socket(AF_INET, SOCK_DGRAM | SOCK_NONBLOCK | SOCK_CLOEXEC, 0);
  if (fd_ < 0) return error(Errc::kIoError, name_ + ": socket(): " + std::strerror(errno));
  buf_.assign(cfg_.max_datagram, 0);
  scratch_.reserve(cfg_.max_bones);
  offsets_by_index_.reserve(cfg_.max_bones);
  cached_names_ = nullptr;
  cached_count_ = 0;
  t0_ns_ = now();
  counters_.healthy.store(true);
  return Status::ok();
}

std::int64_t VmcSink::now() const noexcept { return cfg_.clock_ns ? cfg_.clock_ns() : now_ns(); }

float VmcSink::wire_time(std::int64_t elapsed_ns) noexcept {
  constexpr std::int64_t kPeriod = kTimeWrapSeconds * 1'000'000'000;
  // Reduced as an integer (exact), so only the final value is rounded to float.
  const std::int64_t r = (elapsed_ns % kPeriod + kPeriod) % kPeriod;
  const float t = static_cast<float>(static_cast<double>(r) * 1e-9);
  // The last 0.12 ms of a period round up to the period itself, which is 0 after the wrap.
  return t < static_cast<float>(kTimeWrapSeconds) ? t : 0.f;
}

void VmcSink::close() noexcept {
  if (fd_ >= 0) ::close(fd_);
  fd_ = -1;
}

bool VmcSink::flush() noexcept {
  const std::size_t header = cfg_.bundle ? kOscBundleHeaderSize : 0;
  if (used_ <= header) return true;
  const ssize_t n = ::sendto(fd_, buf_.data(), used_, MSG_DONTWAIT,
                             reinterpret_cast<const sockaddr*>(addr_.data()), sizeof(sockaddr_in));
  if (n < 0) {
    const int e = errno;
    if (e == EAGAIN || e == EWOULDBLOCK || e == ENOBUFS) {
      dropped_ = true;
    } else {
      failed_ = true;
      counters_.last_errno.store(e, std::memory_order_relaxed);
    }
  } else {
    counters_.messages_sent.fetch_add(1, std::memory_order_relaxed);
    counters_.bytes_sent.fetch_add(static_cast<std::uint64_t>(n), std::memory_order_relaxed);
  }
  used_ = cfg_.bundle ? osc_encode_bundle_header(buf_.data(), buf_.size()) : 0;
  return n >= 0;
}

bool VmcSink::append(std::string_view address, const OscArg* args, std::size_t n) noexcept {
  const std::size_t size = osc_message_size(address, args, n);
  if (cfg_.bundle) {
    if (kOscBundleHeaderSize + 4 + size > buf_.size()) return false;  // can never fit
    if (used_ + 4 + size > buf_.size()) flush();
    char* p = buf_.data() + used_;
    const auto s = static_cast<std::uint32_t>(size);
    p[0] = static_cast<char>(s >> 24);
    p[1] = static_cast<char>(s >> 16);
    p[2] = static_cast<char>(s >> 8);
    p[3] = static_cast<char>(s);
    used_ += 4 + osc_encode_message(p + 4, buf_.size() - used_ - 4, address, args, n);
    return true;
  }
  used_ = osc_encode_message(buf_.data(), buf_.size(), address, args, n);
  if (used_ == 0) return false;
  // A full socket buffer is a drop and a send error a failure; flush() records which. False
  // here means only "does not fit", or a drop would be counted as an error.
  flush();
  return true;
}

SendResult VmcSink::send_unity(std::span<const VmcBone> bones, const VmcBone* root) noexcept {
  if (fd_ < 0) return SendResult::kClosed;
  failed_ = dropped_ = false;
  used_ = cfg_.bundle ? osc_encode_bundle_header(buf_.data(), buf_.size()) : 0;
  bool too_big = false;
  auto pose_args = [](std::string_view name, const VmcBone& b, OscArg* a) {
    a[0] = OscArg::Str(name);
    for (int k = 0; k < 3; ++k) a[1 + k] = OscArg::Float(b.position[static_cast<size_t>(k)]);
    for (int k = 0; k < 4; ++k) a[4 + k] = OscArg::Float(b.rotation_xyzw[static_cast<size_t>(k)]);
  };
  OscArg args[8];
  if (cfg_.send_root) {
    const VmcBone origin{};
    pose_args("root", root ? *root : origin, args);
    too_big |= !append(kRootPos, args, 8);
  }
  for (const VmcBone& b : bones) {
    pose_args(b.name, b, args);
    too_big |= !append(kBonePos, args, 8);
  }
  if (cfg_.send_ok) {
    args[0] = OscArg::Int(1);
    too_big |= !append("/VMC/Ext/OK", args, 1);
  }
  if (cfg_.send_time) {
    args[0] = OscArg::Float(wire_time(now() - t0_ns_));
    too_big |= !append("/VMC/Ext/T", args, 1);
  }
  if (cfg_.bundle) flush();
  if (failed_ || too_big) {
    counters_.errors.fetch_add(1, std::memory_order_relaxed);
    return SendResult::kError;
  }
  return counters_.count(dropped_ ? SendResult::kDropped : SendResult::kSent);
}

SendResult VmcSink::send(const OutputFrame& frame) noexcept {
  if (fd_ < 0) return SendResult::kClosed;
  const std::size_t nb = frame.avatar_bone_names.size();
  if (nb == 0 || frame.avatar_bone_rotations_xyzw.size() != nb * 4)
    return counters_.count(SendResult::kSkipped);
  if (nb > cfg_.max_bones) {
    counters_.errors.fetch_add(1, std::memory_order_relaxed);
    return SendResult::kError;
  }
  if (cached_names_ != frame.avatar_bone_names.data() || cached_count_ != nb) {
    // Producer keeps the names alive for the run: resolve offsets once (capacity reserved).
    offsets_by_index_.resize(nb);
    for (std::size_t i = 0; i < nb; ++i) {
      offsets_by_index_[i] = {0.f, 0.f, 0.f};
      for (const auto& [n, o] : cfg_.bone_offsets)
        if (n == frame.avatar_bone_names[i]) offsets_by_index_[i] = o;
    }
    cached_names_ = frame.avatar_bone_names.data();
    cached_count_ = nb;
  }
  scratch_.resize(nb);
  for (std::size_t i = 0; i < nb; ++i) {
    VmcBone& b = scratch_[i];
    b.name = frame.avatar_bone_names[i];
    const float* q = frame.avatar_bone_rotations_xyzw.data() + 4 * i;
    // Right-handed y-up -> Unity: mirror x.
    b.rotation_xyzw = {q[0], -q[1], -q[2], q[3]};
    if (b.name == "Hips")
      b.position = {-frame.root_position[0], frame.root_position[1], frame.root_position[2]};
    else
      b.position = offsets_by_index_[i];
  }
  return send_unity(scratch_);
}

Result<std::unique_ptr<Sink>> make_vmc_sink(const VmcSinkConfig& config) {
  auto s = std::make_unique<VmcSink>(config);
  if (auto st = s->open(); !st) return st;
  return std::unique_ptr<Sink>(std::move(s));
}

}  // namespace anim::transports::vmc
