#include "runtime/engine/reload_diff.hpp"

namespace anim::engine {

std::vector<std::string> keys_needing_restart(const RuntimeParams& a, const RuntimeParams& b) {
  std::vector<std::string> keys;
  auto check = [&](bool differs, const char* key) {
    if (differs) keys.emplace_back(key);
  };
  // [model]
  check(a.model.bundle != b.model.bundle, "[model] bundle");
  check(a.model.fake != b.model.fake, "[model] fake");
  check(a.model.fake_delay_ms_per_frame != b.model.fake_delay_ms_per_frame,
        "[model] fake_delay_ms_per_frame");
  check(a.model.torch_threads != b.model.torch_threads, "[model] torch_threads");
  check(a.model.device != b.model.device, "[model] device");
  check(a.model.guidance != b.model.guidance, "[model] guidance");
  check(a.model.eta != b.model.eta, "[model] eta");
  check(a.model.bpe_denoising_step != b.model.bpe_denoising_step, "[model] bpe_denoising_step");
  check(a.model.attention_window != b.model.attention_window, "[model] attention_window");
  check(a.model.attention_window_min_t != b.model.attention_window_min_t,
        "[model] attention_window_min_t");
  check(a.model.attention_full_zone != b.model.attention_full_zone, "[model] attention_full_zone");
  check(a.model.jump_guard_speed != b.model.jump_guard_speed, "[model] jump_guard_speed");
  // [publish]; fps comes from the model, not from the file.
  check(a.publish.rate_hz != b.publish.rate_hz, "[publish] rate_hz");
  check(a.publish.soft_frames != b.publish.soft_frames, "[publish] soft_frames");
  check(a.publish.realtime != b.publish.realtime, "[publish] realtime");
  check(a.publish.rt_priority != b.publish.rt_priority, "[publish] rt_priority");
  // [host]
  check(a.host.blas_threads != b.host.blas_threads, "[host] blas_threads");
  check(a.host.cpu_latency_us != b.host.cpu_latency_us, "[host] cpu_latency_us");
  check(a.host.lock_memory != b.host.lock_memory, "[host] lock_memory");
  // [zmq]
  check(a.command.endpoint != b.command.endpoint, "[zmq] command");
  check(a.command.max_message_bytes != b.command.max_message_bytes, "[zmq] max_message_bytes");
  check(a.pub.endpoint != b.pub.endpoint, "[zmq] stream");
  check(a.pub.sndhwm != b.pub.sndhwm, "[zmq] sndhwm");
  check(a.topics.pose != b.topics.pose || a.topics.frame != b.topics.frame ||
            a.topics.meta != b.topics.meta || a.topics.status != b.topics.status ||
            a.robot.topic_joints != b.robot.topic_joints ||
            a.robot.topic_avatar != b.robot.topic_avatar,
        "[zmq] topic_*");
  check(a.security.secret_key_file != b.security.secret_key_file ||
            a.security.clients_file != b.security.clients_file ||
            a.security.allow_insecure_remote != b.security.allow_insecure_remote,
        "[zmq] curve_secret_key_file/curve_clients_file/allow_insecure_remote");
  // [robot], [safety], [can], [vmc]
  check(a.robot.retarget != b.robot.retarget, "[robot] retarget");
  check(a.robot.urdf != b.robot.urdf, "[robot] urdf");
  check(a.robot.safety != b.robot.safety, "[safety] config");
  check(a.robot.estop != b.robot.estop, "[safety] estop");
  check(a.robot.can != b.robot.can, "[can] enabled");
  check(a.robot.can_robot != b.robot.can_robot, "[can] robot");
  check(a.robot.can_bus != b.robot.can_bus, "[can] bus");
  check(a.robot.can_record != b.robot.can_record, "[can] record");
  check(a.robot.can_record_max_mb != b.robot.can_record_max_mb, "[can] record_max_mb");
  check(a.robot.can_feedback_timeout_ms != b.robot.can_feedback_timeout_ms,
        "[can] feedback_timeout_ms");
  check(a.robot.vmc != b.robot.vmc, "[vmc] enabled");
  check(a.robot.vmc_host != b.robot.vmc_host, "[vmc] host");
  check(a.robot.vmc_port != b.robot.vmc_port, "[vmc] port");
  // [viewer]
  check(a.viewer.enabled != b.viewer.enabled, "[viewer] enabled");
  check(a.viewer.host != b.viewer.host || a.viewer.port != b.viewer.port ||
            a.viewer.allow_remote != b.viewer.allow_remote ||
            a.viewer.max_clients != b.viewer.max_clients ||
            a.viewer.client_queue != b.viewer.client_queue,
        "[viewer] host/port/allow_remote/max_clients/client_queue");
  check(a.viewer.web_root != b.viewer.web_root, "[viewer] web_root");
  return keys;
}

}  // namespace anim::engine
