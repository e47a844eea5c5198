// keypose export-onnx: a trained model folder as an ONNX file for other runtimes
// (keypose/onnx_export.h says what goes in and comes out).
#include <cstdio>
#include <nlohmann/json.hpp>

#include "apps/commands.h"
#include "keypose/onnx_export.h"

namespace kp::app {

void add_export_onnx_command(CLI::App& app, const GlobalOptions& global) {
  struct Options {
    std::string model, out;
    bool json = false;
  };
  auto o = std::make_shared<Options>();
  auto* cmd = app.add_subcommand("export-onnx", "Write a trained model as ONNX (opset 13) for other runtimes");
  cmd->add_option("--model", o->model, "Model folder from keypose train")->required()->check(CLI::ExistingDirectory);
  cmd->add_option("--out", o->out, "The .onnx file to write")->required();
  cmd->add_flag("--json", o->json, "Print what was written as JSON");
  cmd->callback([o, &global] {
    Context ctx({global.device});
    const LoadedModel m = load_model(ctx, o->model);
    const OnnxExportInfo info = export_onnx(keypose_network(*m.model, "export-onnx"), m.info, o->out);
    const ModelSpec& spec = m.info.spec;
    if (o->json) {
      std::printf("%s\n", nlohmann::json{{"out", o->out},
                                         {"nodes", info.nodes},
                                         {"initializers", info.initializers},
                                         {"parameters", info.parameters},
                                         {"fusion", fusion_name(spec.fusion)},
                                         {"head", spec.regression ? "regression" : "integral"},
                                         {"input", {"images", {"batch", 6, spec.crop_height, spec.crop_width}}}}
                              .dump(2)
                              .c_str());
      return;
    }
    std::printf(
        "%s: %lld nodes, %lld parameters (%s fusion, %s head); input images [batch, 6, %d, %d], output uvd "
        "[batch, %d, 3]%s\n",
        o->out.c_str(), static_cast<long long>(info.nodes), static_cast<long long>(info.parameters),
        fusion_name(spec.fusion), spec.regression ? "regression" : "integral", spec.crop_height, spec.crop_width,
        spec.num_kp, spec.regression ? "" : " and prob [batch, K, H, W]");
  });
}

}  // namespace kp::app
