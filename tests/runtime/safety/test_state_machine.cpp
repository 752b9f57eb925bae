// Every edge of the safety state machine (see state_machine.hpp), including the ones that
// must NOT fire.
#include <gtest/gtest.h>

#include "runtime/safety/state_machine.hpp"

namespace anim::safety {
namespace {

using S = SafetyState;
using R = FaultReason;

struct Sm {
  SafetyStateMachine m;
  double t = 0;
  Sm() { m.configure(0.1, 1.0); }
  // One frame 10 ms later with the given inputs on top of a healthy default.
  S step(StateInputs in = {}) {
    t += 0.01;
    in.t = t;
    return m.step(in);
  }
  static StateInputs healthy() {
    StateInputs in;
    in.have_fresh_frame = true;
    return in;
  }
  S enable() {
    auto in = healthy();
    in.enable_request = true;
    return step(in);
  }
  void to_running() {
    ASSERT_EQ(enable(), S::kEnabling);
    for (int i = 0; i < 20 && m.state() != S::kRunning; ++i) step(healthy());
    ASSERT_EQ(m.state(), S::kRunning);
  }
};

StateInputs with(void (*f)(StateInputs&)) {
  StateInputs in = Sm::healthy();
  f(in);
  return in;
}

TEST(SafetyStateMachine, DisabledToEnablingOnRequest) {
  Sm s;
  EXPECT_EQ(s.step(Sm::healthy()), S::kDisabled);
  EXPECT_EQ(s.enable(), S::kEnabling);
}

TEST(SafetyStateMachine, DisabledToFaultedOnEStopOrFault) {
  Sm a;
  EXPECT_EQ(a.step(with([](StateInputs& i) { i.estop_latched = true; })), S::kFaulted);
  EXPECT_EQ(a.m.reason(), R::kEStop);
  Sm b;
  EXPECT_EQ(b.step(with([](StateInputs& i) { i.fault = true; })), S::kFaulted);
  EXPECT_EQ(b.m.reason(), R::kExternal);
}

TEST(SafetyStateMachine, DisabledIgnoresWatchdogAndDisable) {
  Sm s;
  EXPECT_EQ(s.step(with([](StateInputs& i) {
    i.watchdog_expired = true;
    i.have_fresh_frame = false;
    i.disable_request = true;
  })),
            S::kDisabled);
}

TEST(SafetyStateMachine, EnablingWaitsForSettleThenRuns) {
  Sm s;
  s.enable();
  // settle 0.1 s at 10 ms frames: 9 frames certainly still enabling, running within 2 more
  // (the exact frame depends on floating-point time accumulation).
  for (int i = 0; i < 8; ++i) EXPECT_EQ(s.step(Sm::healthy()), S::kEnabling) << i;
  S st = s.step(Sm::healthy());
  if (st != S::kRunning) st = s.step(Sm::healthy());
  if (st != S::kRunning) st = s.step(Sm::healthy());
  EXPECT_EQ(st, S::kRunning);
}

TEST(SafetyStateMachine, EnablingWaitsForFreshFrames) {
  Sm s;
  s.enable();
  StateInputs stale = Sm::healthy();
  stale.have_fresh_frame = false;
  for (int i = 0; i < 30; ++i) EXPECT_EQ(s.step(stale), S::kEnabling);
  EXPECT_EQ(s.step(Sm::healthy()), S::kRunning);
}

TEST(SafetyStateMachine, EnablingToFaultedOnWatchdogAfterSettle) {
  Sm s;
  s.enable();
  StateInputs dead = Sm::healthy();
  dead.have_fresh_frame = false;
  dead.watchdog_expired = true;
  S st = S::kEnabling;
  for (int i = 0; i < 30 && st == S::kEnabling; ++i) st = s.step(dead);
  EXPECT_EQ(st, S::kFaulted);
  EXPECT_EQ(s.m.reason(), R::kWatchdog);
}

TEST(SafetyStateMachine, EnablingToDisabledOnDisable) {
  Sm s;
  s.enable();
  EXPECT_EQ(s.step(with([](StateInputs& i) { i.disable_request = true; })), S::kDisabled);
}

TEST(SafetyStateMachine, EnablingToFaultedOnEStopAndFault) {
  Sm a;
  a.enable();
  EXPECT_EQ(a.step(with([](StateInputs& i) { i.estop_latched = true; })), S::kFaulted);
  EXPECT_EQ(a.m.reason(), R::kEStop);
  Sm b;
  b.enable();
  EXPECT_EQ(b.step(with([](StateInputs& i) {
    i.fault = true;
    i.fault_reason = FaultReason::kGpioError;
  })),
            S::kFaulted);
  EXPECT_EQ(b.m.reason(), R::kGpioError);
}

TEST(SafetyStateMachine, RunningDisableIsANormalStopEndingDisabled) {
  Sm s;
  s.to_running();
  EXPECT_EQ(s.step(with([](StateInputs& i) { i.disable_request = true; })), S::kStopping);
  EXPECT_FALSE(s.m.stopping_for_fault());
  EXPECT_EQ(s.step(Sm::healthy()), S::kStopping);  // not at rest yet
  EXPECT_EQ(s.step(with([](StateInputs& i) { i.at_rest = true; })), S::kDisabled);
  EXPECT_EQ(s.m.reason(), R::kNone);
}

TEST(SafetyStateMachine, RunningTripsStopThenFault) {
  struct Case {
    void (*set)(StateInputs&);
    R want;
  } cases[] = {
      {[](StateInputs& i) { i.estop_latched = true; }, R::kEStop},
      {[](StateInputs& i) { i.fault = true; }, R::kExternal},
      {[](StateInputs& i) {
         i.fault = true;
         i.fault_reason = R::kPjViolation;
       },
       R::kPjViolation},
      {[](StateInputs& i) {
         i.watchdog_expired = true;
         i.have_fresh_frame = false;
       },
       R::kWatchdog},
  };
  for (const auto& c : cases) {
    Sm s;
    s.to_running();
    EXPECT_EQ(s.step(with(c.set)), S::kStopping);
    EXPECT_TRUE(s.m.stopping_for_fault());
    EXPECT_EQ(s.m.reason(), c.want);
    StateInputs rest = with(c.set);
    rest.at_rest = true;
    EXPECT_EQ(s.step(rest), S::kFaulted);
    EXPECT_EQ(s.m.reason(), c.want);
  }
}

TEST(SafetyStateMachine, RunningIgnoresRepeatedEnable) {
  Sm s;
  s.to_running();
  EXPECT_EQ(s.enable(), S::kRunning);
}

TEST(SafetyStateMachine, NormalStopEscalatesOnEStop) {
  Sm s;
  s.to_running();
  s.step(with([](StateInputs& i) { i.disable_request = true; }));
  EXPECT_EQ(s.step(with([](StateInputs& i) { i.estop_latched = true; })), S::kStopping);
  EXPECT_TRUE(s.m.stopping_for_fault());
  EXPECT_EQ(s.m.reason(), R::kEStop);
  EXPECT_EQ(s.step(with([](StateInputs& i) {
    i.estop_latched = true;
    i.at_rest = true;
  })),
            S::kFaulted);
}

TEST(SafetyStateMachine, WatchdogStopBecomesEStopStopWhenPressed) {
  Sm s;
  s.to_running();
  s.step(with([](StateInputs& i) { i.watchdog_expired = true; }));
  EXPECT_EQ(s.m.reason(), R::kWatchdog);
  s.step(with([](StateInputs& i) { i.estop_latched = true; }));
  EXPECT_EQ(s.m.reason(), R::kEStop);
  // ...and a later, lesser fault does not overwrite it.
  s.step(with([](StateInputs& i) {
    i.estop_latched = true;
    i.fault = true;
  }));
  EXPECT_EQ(s.m.reason(), R::kEStop);
}

TEST(SafetyStateMachine, StopTimeoutFaults) {
  Sm a;  // normal stop that never reaches rest
  a.to_running();
  a.step(with([](StateInputs& i) { i.disable_request = true; }));
  S st = S::kStopping;
  for (int i = 0; i < 200 && st == S::kStopping; ++i) st = a.step(Sm::healthy());
  EXPECT_EQ(st, S::kFaulted);
  EXPECT_EQ(a.m.reason(), R::kStopTimeout);
  Sm b;  // fault stop that never reaches rest keeps its reason
  b.to_running();
  b.step(with([](StateInputs& i) { i.estop_latched = true; }));
  st = S::kStopping;
  for (int i = 0; i < 200 && st == S::kStopping; ++i) {
    st = b.step(with([](StateInputs& in) { in.estop_latched = true; }));
  }
  EXPECT_EQ(st, S::kFaulted);
  EXPECT_EQ(b.m.reason(), R::kEStop);
}

TEST(SafetyStateMachine, StoppingIgnoresEnable) {
  Sm s;
  s.to_running();
  s.step(with([](StateInputs& i) { i.disable_request = true; }));
  EXPECT_EQ(s.enable(), S::kStopping);
}

TEST(SafetyStateMachine, FaultedResetNeedsReleasedEStopAndNoFault) {
  Sm s;
  s.step(with([](StateInputs& i) { i.estop_latched = true; }));
  ASSERT_EQ(s.m.state(), S::kFaulted);
  EXPECT_EQ(s.enable(), S::kFaulted);  // enable is ignored while faulted
  EXPECT_EQ(s.step(with([](StateInputs& i) {
    i.reset_request = true;
    i.estop_latched = true;
  })),
            S::kFaulted);
  EXPECT_EQ(s.step(with([](StateInputs& i) {
    i.reset_request = true;
    i.fault = true;
  })),
            S::kFaulted);
  EXPECT_EQ(s.step(Sm::healthy()), S::kFaulted);  // no reset request: stays
  EXPECT_EQ(s.step(with([](StateInputs& i) { i.reset_request = true; })), S::kDisabled);
  EXPECT_EQ(s.m.reason(), R::kNone);
  EXPECT_EQ(s.enable(), S::kEnabling);
}

TEST(SafetyStateMachine, EStopCategory0DisablesAtOnce) {
  Sm s;
  s.m.configure(0.1, 1.0, 0);
  s.to_running();
  EXPECT_EQ(s.step(with([](StateInputs& i) { i.estop_latched = true; })), S::kFaulted);
  EXPECT_EQ(s.m.reason(), R::kEStop);
  Sm n;  // ...also from a normal stop; other faults still stop in a controlled way
  n.m.configure(0.1, 1.0, 0);
  n.to_running();
  EXPECT_EQ(n.step(with([](StateInputs& i) { i.fault = true; })), S::kStopping);
  EXPECT_EQ(n.step(with([](StateInputs& i) { i.estop_latched = true; })), S::kFaulted);
}

TEST(SafetyStateMachine, Names) {
  EXPECT_STREQ(to_string(S::kStopping), "stopping");
  EXPECT_STREQ(to_string(R::kWatchdog), "watchdog");
}

}  // namespace
}  // namespace anim::safety
