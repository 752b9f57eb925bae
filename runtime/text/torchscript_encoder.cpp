#include "runtime/text/torchscript_encoder.hpp"

namespace anim::text {

namespace {
torch::Tensor run(torch::jit::script::Module& m, const std::vector<std::string>& texts) {
  c10::List<std::string> list;
  for (const auto& t : texts) list.push_back(t);
  return m.forward({list}).toTensor().to(torch::kFloat);
}
}  // namespace

Result<std::unique_ptr<TorchScriptTextEncoder>> TorchScriptTextEncoder::load(
    const std::string& module_path, Vocabulary vocab) {
  try {
    auto m = torch::jit::load(module_path);
    m.eval();
    torch::NoGradGuard ng;
    auto probe = run(m, {"walk"});
    if (probe.dim() != 2 || probe.size(0) != 1) {
      return error(Errc::kInvalidArgument, module_path +
                                               ": forward(List[str]) must return [N, dim], got " +
                                               std::to_string(probe.dim()) + "-d tensor");
    }
    return std::unique_ptr<TorchScriptTextEncoder>(
        new TorchScriptTextEncoder(std::move(m), std::move(vocab), probe.size(1)));
  } catch (const std::exception& e) {
    std::string msg = e.what();
    if (auto nl = msg.find('\n'); nl != std::string::npos) msg.resize(nl);
    return error(Errc::kParseError,
                 "cannot load TorchScript text encoder " + module_path + ": " + msg);
  }
}

torch::Tensor TorchScriptTextEncoder::encode(const std::vector<std::string>& texts) {
  torch::NoGradGuard ng;
  return run(module_, texts);
}

Understanding TorchScriptTextEncoder::understand(const std::string& text) const {
  return text::understand(vocab_, text);
}

}  // namespace anim::text
