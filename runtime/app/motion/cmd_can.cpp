// `motion can ...`: record a bus to a candump log, decode MIT frames, send frames by hand.
#include <algorithm>
#include <atomic>
#include <csignal>
#include <cstdio>
#include <iomanip>
#include <iostream>
#include <vector>

#include "runtime/app/motion/command_registry.hpp"
#include "transports/can/bus.hpp"
#include "transports/can/can_config.hpp"
#include "transports/can/candump.hpp"

namespace {

namespace can = anim::transports::can;

constexpr anim::cli::Fail fail{"motion can"};

struct RecordArgs {
  std::string bus, out;
  double duration = 0;
  long count = 0;
};

void record(const RecordArgs& a) {
  auto bus = can::open_bus(a.bus);
  if (!bus) fail("record", bus.message());
  can::CandumpWriter w;
  if (auto st = w.open(a.out); !st) fail("record", st.message());
  anim::cli::install_stop_signals();
  const std::int64_t end =
      a.duration > 0 ? can::now_mono_ns() + static_cast<std::int64_t>(a.duration * 1e9) : INT64_MAX;
  // On the simulated bus, frames of different senders can arrive out of causal order (a motor's
  // reply before the command it answers); stamping with the sender's clock and writing through
  // a short reorder window keeps the log in bus order. SocketCAN frames use the receive time.
  struct Pending {
    std::int64_t t;
    std::uint64_t n;
    can::CanFrame f;
  };
  std::vector<Pending> pending;
  std::uint64_t counter = 0;
  constexpr std::int64_t kWindowNs = 20'000'000;
  auto write_older_than = [&](std::int64_t limit) {
    std::sort(pending.begin(), pending.end(), [](const Pending& x, const Pending& y) {
      return x.t != y.t ? x.t < y.t : x.n < y.n;
    });
    std::size_t k = 0;
    for (; k < pending.size() && pending[k].t <= limit; ++k) {
      if (a.count > 0 && static_cast<long>(w.lines()) >= a.count) break;
      w.write(pending[k].t, (*bus)->iface(), pending[k].f);
    }
    pending.erase(pending.begin(), pending.begin() + static_cast<std::ptrdiff_t>(k));
  };
  std::int64_t last_flush = can::now_mono_ns();
  while (!anim::cli::stop_requested().load() && can::now_mono_ns() < end &&
         (a.count <= 0 || static_cast<long>(w.lines()) < a.count)) {
    (*bus)->wait(std::chrono::milliseconds(5));
    can::CanFrame f;
    can::RxMeta m;
    while ((*bus)->receive(f, &m))
      pending.push_back({m.t_sent_wall_ns != 0 ? m.t_sent_wall_ns : m.t_wall_ns, counter++, f});
    write_older_than(can::now_wall_ns() - kWindowNs);
    if (can::now_mono_ns() - last_flush > 200'000'000) {
      // Stop at the first failed write (disk full): a log with a hole in it reads as a bus
      // that went quiet, so it must not end with a success message.
      if (!w.flush()) break;
      last_flush = can::now_mono_ns();
    }
  }
  write_older_than(INT64_MAX);
  if (auto cst = w.close(); !cst) fail("record", cst.message());
  const auto st = (*bus)->stats();
  std::cerr << "motion can record: " << w.lines() << " frames from " << a.bus << " to " << a.out;
  if (st.rx_gaps) std::cerr << " (" << st.rx_gaps << " frames missed: recorder too slow)";
  std::cerr << "\n";
}

struct DecodeArgs {
  std::string robot, protocol = "cubemars", file = "-";
};

void decode(const DecodeArgs& a) {
  can::RobotCanConfig cfg;
  const bool have_robot = !a.robot.empty();
  if (have_robot) {
    auto c = can::load_robot_can_config(a.robot);
    if (!c) fail("decode", c.message());
    cfg = *c;
  } else {
    if (a.protocol == "katz")
      cfg.protocol = can::MitVariant::kKatz;
    else if (a.protocol == "damiao")
      cfg.protocol = can::MitVariant::kDamiao;
    else if (a.protocol != "cubemars")
      fail("decode", "unknown --protocol '" + a.protocol + "'");
  }
  std::FILE* in = a.file == "-" ? stdin : std::fopen(a.file.c_str(), "r");
  if (in == nullptr) fail("decode", "cannot open '" + a.file + "'");
  char buf[1024];
  std::size_t line_no = 0;
  std::cout << std::fixed << std::setprecision(4);
  while (std::fgets(buf, sizeof buf, in) != nullptr) {
    ++line_no;
    auto e = can::parse_candump_line(buf);
    if (!e) {
      if (e.status().code() != anim::Errc::kNotFound)
        std::cerr << a.file << ":" << line_no << ": " << e.message() << "\n";
      continue;
    }
    const can::CanFrame& f = e->frame;
    std::cout << "(" << e->t_ns / 1'000'000'000 << "." << std::setw(6) << std::setfill('0')
              << (e->t_ns % 1'000'000'000) / 1000 << std::setfill(' ') << ") " << e->iface << " "
              << can::format_frame(f) << "  ";
    const std::uint32_t id = f.arbitration_id();
    const int j = have_robot ? cfg.joint_for_command(0, id) : -1;
    const can::MitRanges ranges =
        j >= 0 ? cfg.joints[static_cast<std::size_t>(j)].ranges : can::MitRanges{};
    const std::string who =
        j >= 0 ? cfg.joints[static_cast<std::size_t>(j)].name : "motor " + std::to_string(id);
    if (f.error()) {
      std::cout << "error frame\n";
    } else if (auto s = can::as_special(f)) {
      std::cout << who << ": "
                << (*s == can::MitSpecial::kEnter  ? "enter motor mode"
                    : *s == can::MitSpecial::kExit ? "exit motor mode"
                                                   : "set zero")
                << "\n";
    } else if (const int rj = have_robot ? cfg.joint_for_reply(0, f) : -1;
               rj >= 0 ||
               (!have_robot && (f.len == 6 || (f.len == 8 && id == cfg.master_id &&
                                               cfg.protocol != can::MitVariant::kDamiao)))) {
      const can::MitRanges rr =
          rj >= 0 ? cfg.joints[static_cast<std::size_t>(rj)].ranges : can::MitRanges{};
      auto r = can::parse_reply(f, cfg.protocol, rr);
      if (!r) {
        std::cout << "?\n";
        continue;
      }
      std::cout << (rj >= 0 ? cfg.joints[static_cast<std::size_t>(rj)].name
                            : "motor " + std::to_string(r->motor_id))
                << " reply: p=" << r->p << " v=" << r->v << " t=" << r->t;
      if (r->has_temperature) std::cout << " temp=" << r->temperature << " err=" << int(r->error);
      std::cout << "\n";
    } else if (auto c = can::decode_command(f, ranges)) {
      std::cout << who << ": p=" << c->p << " v=" << c->v << " kp=" << c->kp << " kd=" << c->kd
                << " t_ff=" << c->t_ff;
      if (j >= 0) {
        float q = 0;
        can::motor_to_joint(cfg.joints[static_cast<std::size_t>(j)], c->p, 0, 0, &q, nullptr,
                            nullptr);
        std::cout << " (joint q=" << q << ")";
      }
      std::cout << "\n";
    } else {
      std::cout << "-\n";
    }
  }
  if (in != stdin) std::fclose(in);
}

struct SendArgs {
  std::string bus;
  std::vector<std::string> frames;
  int wait_ms = 20;
  bool raw = false;
};

void send(const SendArgs& a) {
  // Frames typed here reach the motors without the safety layer; on a real bus that must be a
  // deliberate choice, as `motion replay --raw` is.
  if (a.bus.rfind("socketcan:", 0) == 0 && !a.raw)
    fail("send", "frames to " + a.bus +
                     " bypass every joint limit; add --raw to send them anyway (sim: buses "
                     "need no flag)");
  auto bus = can::open_bus(a.bus);
  if (!bus) fail("send", bus.message());
  std::vector<can::CanFrame> fs;
  for (const auto& t : a.frames) {
    auto f = can::parse_frame(t);
    if (!f) fail("send", "'" + t + "': " + f.message());
    fs.push_back(*f);
  }
  const auto n = (*bus)->send(fs);
  if (n != fs.size())
    fail("send", std::to_string(fs.size() - n) + " frame(s) not accepted (nobody on the bus?)");
  // Print replies that arrive shortly after (handy with simmotors).
  const std::int64_t end = can::now_mono_ns() + a.wait_ms * 1'000'000LL;
  while (can::now_mono_ns() < end) {
    (*bus)->wait(std::chrono::milliseconds(2));
    can::CanFrame f;
    can::RxMeta m;
    while ((*bus)->receive(f, &m))
      std::cout << can::format_candump_line(m.t_wall_ns, (*bus)->iface(), f);
  }
}

void reg(CLI::App& app) {
  auto* sub = app.add_subcommand("can", "CAN tools: record, decode, send");
  sub->require_subcommand(1);
  static RecordArgs ra;
  auto* r = sub->add_subcommand("record", "Record a bus to a candump log (Ctrl-C to stop)");
  r->add_option("--bus", ra.bus, "sim:NAME or socketcan:IFACE")->required();
  r->add_option("OUT", ra.out, "output .log (\"-\" = stdout)")->required();
  r->add_option("--duration", ra.duration, "seconds (0 = until Ctrl-C)");
  r->add_option("--count,-n", ra.count, "stop after N frames");
  r->callback([] { record(ra); });
  static DecodeArgs da;
  auto* d = sub->add_subcommand("decode", "Decode candump lines (stdin or FILE) as MIT frames");
  d->add_option("FILE", da.file, "candump log, default stdin");
  d->add_option("--robot", da.robot, "robot CAN config: joint names, ranges, protocol");
  d->add_option("--protocol", da.protocol,
                "katz|cubemars|damiao when no --robot (default ranges AK80-9)");
  d->callback([] { decode(da); });
  static SendArgs sa;
  auto* s = sub->add_subcommand("send", "Send frames (cansend syntax, e.g. 001#FFFFFFFFFFFFFFFC)");
  s->add_option("--bus", sa.bus, "sim:NAME or socketcan:IFACE")->required();
  s->add_option("FRAMES", sa.frames, "frames")->required();
  s->add_option("--wait-ms", sa.wait_ms, "print replies arriving within this time");
  s->add_flag("--raw", sa.raw, "required for socketcan: frames bypass the safety layer");
  s->callback([] { send(sa); });
}

}  // namespace

ANIM_REGISTER_COMMAND("can", reg);
