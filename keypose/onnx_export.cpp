#include "keypose/onnx_export.h"

#include <onnx/onnx_pb.h>

#include <set>
#include <string>

#include "core/atomic_file.h"
#include "core/error.h"
#include "core/version.h"
#include "keypose/data/batch.h"

namespace kp {

namespace {

constexpr float kSlope = 0.1f;  // leaky ReLU, as in the model

// Builds the graph: names values, adds nodes and constant initializers.
class GraphBuilder {
 public:
  explicit GraphBuilder(onnx::GraphProto& g) : g_(g) {}

  std::string constant(const std::string& name, const std::vector<std::int64_t>& shape, const std::vector<float>& v) {
    onnx::TensorProto* t = g_.add_initializer();
    t->set_name(name);
    t->set_data_type(onnx::TensorProto::FLOAT);
    for (auto d : shape) t->add_dims(d);
    t->set_raw_data(std::string(reinterpret_cast<const char*>(v.data()), v.size() * sizeof(float)));
    return name;
  }
  std::string ints(const std::string& name, const std::vector<std::int64_t>& v) {
    onnx::TensorProto* t = g_.add_initializer();
    t->set_name(name);
    t->set_data_type(onnx::TensorProto::INT64);
    t->add_dims(static_cast<std::int64_t>(v.size()));
    for (auto x : v) t->add_int64_data(x);
    return name;
  }
  std::string tensor(const std::string& name, const Tensor& t) {
    const auto& dims = t.shape().dims();
    return constant(name, {dims.begin(), dims.end()}, t.download());
  }

  // One node with one output, named after `out`; returns it.
  onnx::NodeProto* node(const std::string& op, const std::vector<std::string>& inputs, const std::string& out) {
    onnx::NodeProto* n = g_.add_node();
    n->set_op_type(op);
    n->set_name(out);
    for (const auto& i : inputs) n->add_input(i);
    n->add_output(out);
    return n;
  }
  static void attr(onnx::NodeProto* n, const std::string& name, const std::vector<std::int64_t>& v) {
    onnx::AttributeProto* a = n->add_attribute();
    a->set_name(name);
    a->set_type(onnx::AttributeProto::INTS);
    for (auto x : v) a->add_ints(x);
  }
  static void attr(onnx::NodeProto* n, const std::string& name, std::int64_t v) {
    onnx::AttributeProto* a = n->add_attribute();
    a->set_name(name);
    a->set_type(onnx::AttributeProto::INT);
    a->set_i(v);
  }
  static void attr(onnx::NodeProto* n, const std::string& name, float v) {
    onnx::AttributeProto* a = n->add_attribute();
    a->set_name(name);
    a->set_type(onnx::AttributeProto::FLOAT);
    a->set_f(v);
  }

  // A convolution ('same' padding, the model's dilation) with its batch norm and leaky ReLU, or
  // an output convolution with its bias. `tag` keeps the values of the two late-fusion trunks
  // apart; their weights are shared.
  std::string layer(const KeyPoseModel::LayerView& l, const std::string& x, const std::string& tag, float eps) {
    const std::int64_t k = l.weight->dim(2), pad = (k / 2) * l.dilation;
    const std::string w = weight(l.name + ".conv.weight", *l.weight);
    std::vector<std::string> in{x, w};
    if (l.bias) in.push_back(weight(l.name + ".conv.bias", *l.bias));
    const std::string base = l.name + tag;
    onnx::NodeProto* c = node("Conv", in, base + ".conv");
    attr(c, "kernel_shape", {k, k});
    attr(c, "dilations", {l.dilation, l.dilation});
    attr(c, "pads", {pad, pad, pad, pad});
    attr(c, "strides", {1, 1});
    if (!l.beta) return base + ".conv";
    const std::int64_t ch = l.beta->numel();
    const std::string gamma = l.gamma ? weight(l.name + ".bn.gamma", *l.gamma)
                                      : constant_once(l.name + ".bn.gamma", {ch}, std::vector<float>(ch, 1.0f));
    onnx::NodeProto* bn =
        node("BatchNormalization",
             {base + ".conv", gamma, weight(l.name + ".bn.beta", *l.beta),
              weight(l.name + ".bn.running_mean", *l.running_mean), weight(l.name + ".bn.running_var", *l.running_var)},
             base + ".bn");
    attr(bn, "epsilon", eps);
    attr(node("LeakyRelu", {base + ".bn"}, base + ".act"), "alpha", kSlope);
    return base + ".act";
  }

  std::int64_t parameters() const { return parameters_; }  // the model's weights and statistics

  // An initializer added once however many nodes read it (the late-fusion trunks share weights).
  std::string constant_once(const std::string& name, const std::vector<std::int64_t>& shape,
                            const std::vector<float>& v) {
    if (!added_.insert(name).second) return name;
    return constant(name, shape, v);
  }

 private:
  std::string weight(const std::string& name, const Tensor& t) {
    if (!added_.insert(name).second) return name;
    parameters_ += t.numel();
    return tensor(name, t);
  }

  onnx::GraphProto& g_;
  std::set<std::string> added_;
  std::int64_t parameters_ = 0;
};

void value_info(onnx::ValueInfoProto* v, const std::string& name, const std::vector<std::string>& dims_named,
                const std::vector<std::int64_t>& dims) {
  v->set_name(name);
  auto* t = v->mutable_type()->mutable_tensor_type();
  t->set_elem_type(onnx::TensorProto::FLOAT);
  for (std::size_t i = 0; i < dims.size(); ++i) {
    auto* d = t->mutable_shape()->add_dim();
    if (!dims_named[i].empty())
      d->set_dim_param(dims_named[i]);
    else
      d->set_dim_value(dims[i]);
  }
}

}  // namespace

OnnxExportInfo export_onnx(const KeyPoseModel& model, const Checkpoint& info, const std::filesystem::path& out) {
  const ModelSpec& spec = model.spec();
  const std::int64_t k = spec.num_kp, h = spec.crop_height, w = spec.crop_width;
  onnx::ModelProto m;
  m.set_ir_version(onnx::IR_VERSION_2020_5_8);  // IR 7: opset 13 needs no later
  m.set_producer_name("keypose");
  m.set_producer_version(kVersion);
  m.set_doc_string("KeyPose (Liu et al., CVPR 2020) stereo keypoint network, exported by keypose export-onnx");
  m.add_opset_import()->set_version(13);
  auto meta = [&](const std::string& key, const std::string& value) {
    auto* p = m.add_metadata_props();
    p->set_key(key);
    p->set_value(value);
  };
  meta("keypose.num_kp", std::to_string(k));
  meta("keypose.crop_width", std::to_string(w));
  meta("keypose.crop_height", std::to_string(h));
  meta("keypose.crop_offset", std::to_string(spec.crop_offset));
  meta("keypose.fusion", fusion_name(spec.fusion));
  meta("keypose.head", spec.regression ? "regression" : "integral");
  meta("keypose.training_step", std::to_string(info.step));
  meta("keypose.input", detail::concat("left then right crop, RGB planes, (pixel / 255 - mean) / std; mean ",
                                       tod::kImageMean[0], " ", tod::kImageMean[1], " ", tod::kImageMean[2], ", std ",
                                       tod::kImageStd[0], " ", tod::kImageStd[1], " ", tod::kImageStd[2]));
  const auto& mc = info.config.model_camera;
  // The camera the crops come from: images resized to fx (px) and centre-cropped to width x height.
  meta("keypose.model_camera", detail::concat("width ", mc.width, " height ", mc.height, " fx ", mc.fx));

  onnx::GraphProto& g = *m.mutable_graph();
  g.set_name("keypose");
  GraphBuilder b(g);
  value_info(g.add_input(), "images", {"batch", "", "", ""}, {0, 6, h, w});

  // One image's (or both images') features through the trunk, then the head: uv_n [b, K, 2] and
  // (early and mono fusion) d_n [b, K, 1], prob [b, K, H*W].
  struct HeadOut {
    std::string uv, d, prob;
  };
  auto run = [&](const std::string& x, const std::string& tag) {
    std::string y = x;
    for (const auto& l : model.trunk_layers()) y = b.layer(l, y, tag, spec.bn_eps);
    const auto head = model.head_layers();
    HeadOut o;
    if (spec.regression) {
      for (const auto& l : head) y = b.layer(l, y, tag, spec.bn_eps);
      auto* mean = b.node("ReduceMean", {y}, "head" + tag + ".mean");
      GraphBuilder::attr(mean, "axes", std::vector<std::int64_t>{2, 3});
      GraphBuilder::attr(mean, "keepdims", std::int64_t{0});
      const std::int64_t per = spec.fusion == Fusion::late ? 2 : 3;
      const std::string kp =
          b.node("Reshape", {"head" + tag + ".mean", b.ints("head" + tag + ".kp_shape", {0, k, per})},
                 "head" + tag + ".kp")
              ->output(0);
      o.uv = b.node("Slice",
                    {kp, b.ints("head" + tag + ".uv_from", {0}), b.ints("head" + tag + ".uv_to", {2}),
                     b.ints("head" + tag + ".uv_axis", {2})},
                    "head" + tag + ".uv")
                 ->output(0);
      if (per == 3)
        o.d = b.node("Slice",
                     {kp, b.ints("head" + tag + ".d_from", {2}), b.ints("head" + tag + ".d_to", {3}),
                      b.ints("head" + tag + ".uv_axis2", {2})},
                     "head" + tag + ".d")
                  ->output(0);
      return o;
    }
    const std::string flat = b.ints("head" + tag + ".flat_shape", {0, 0, -1});
    const std::string logits = b.layer(head[0], y, tag, spec.bn_eps);
    b.node("Reshape", {logits, flat}, "head" + tag + ".logits");
    GraphBuilder::attr(b.node("Softmax", {"head" + tag + ".logits"}, "head" + tag + ".prob"), "axis", std::int64_t{-1});
    o.prob = "head" + tag + ".prob";
    // Expected pixel (x, y) under the map: a product with the [H*W, 2] grid of pixel indices,
    // then normalised (2u/W - 1, 2v/H - 1).
    std::vector<float> grid(static_cast<std::size_t>(h * w * 2));
    for (std::int64_t i = 0; i < h * w; ++i) {
      grid[static_cast<std::size_t>(2 * i)] = static_cast<float>(i % w);
      grid[static_cast<std::size_t>(2 * i + 1)] = static_cast<float>(i / w);
    }
    b.node("MatMul", {o.prob, b.constant_once("head.grid", {h * w, 2}, grid)}, "head" + tag + ".uv_px");
    b.node("Mul", {"head" + tag + ".uv_px", b.constant("head" + tag + ".uv_scale", {2}, {2.0f / w, 2.0f / h})},
           "head" + tag + ".uv_scaled");
    o.uv = b.node("Add", {"head" + tag + ".uv_scaled", b.constant("head" + tag + ".uv_shift", {2}, {-1, -1})},
                  "head" + tag + ".uv")
               ->output(0);
    if (head.size() > 1) {  // the disparity maps, averaged under the same probabilities
      const std::string disp = b.layer(head[1], y, tag, spec.bn_eps);
      b.node("Reshape", {disp, flat}, "head" + tag + ".disp_flat");
      b.node("Mul", {o.prob, "head" + tag + ".disp_flat"}, "head" + tag + ".disp_weighted");
      auto* sum = b.node("ReduceSum", {"head" + tag + ".disp_weighted", b.ints("head" + tag + ".sum_axis", {2})},
                         "head" + tag + ".d");
      GraphBuilder::attr(sum, "keepdims", std::int64_t{1});
      o.d = "head" + tag + ".d";
    }
    return o;
  };
  auto slice_image = [&](std::int64_t first, const std::string& name) {
    return b
        .node(
            "Slice",
            {"images", b.ints(name + ".from", {first}), b.ints(name + ".to", {first + 3}), b.ints(name + ".axis", {1})},
            name)
        ->output(0);
  };

  HeadOut o;
  if (spec.fusion == Fusion::late) {
    // One trunk and head on each image; d_n = (uL_n - uR_n) / 2 + offset / W.
    const HeadOut l = run(slice_image(0, "left"), ".left");
    const HeadOut r = run(slice_image(3, "right"), ".right");
    auto u_of = [&](const std::string& uv, const std::string& tag) {
      return b
          .node("Slice", {uv, b.ints(tag + ".u_from", {0}), b.ints(tag + ".u_to", {1}), b.ints(tag + ".u_axis", {2})},
                tag + ".u")
          ->output(0);
    };
    b.node("Sub", {u_of(l.uv, "late.left"), u_of(r.uv, "late.right")}, "late.du");
    b.node("Mul", {"late.du", b.constant("late.half", {1}, {0.5f})}, "late.du_half");
    b.node("Add", {"late.du_half", b.constant("late.offset", {1}, {static_cast<float>(spec.crop_offset) / w})},
           "late.d");
    o = l;
    o.d = "late.d";
  } else {
    o = run(spec.fusion == Fusion::mono ? slice_image(0, "left") : "images", "");
  }
  GraphBuilder::attr(b.node("Concat", {o.uv, o.d}, "uvd"), "axis", std::int64_t{2});
  value_info(g.add_output(), "uvd", {"batch", "", ""}, {0, k, 3});
  if (!o.prob.empty()) {
    b.node("Reshape", {o.prob, b.ints("prob_shape", {0, k, h, w})}, "prob");
    value_info(g.add_output(), "prob", {"batch", "", "", ""}, {0, k, h, w});
  }

  OnnxExportInfo result{g.node_size(), g.initializer_size(), b.parameters()};
  write_atomically(out, [&](std::ostream& os) {
    KP_REQUIRE(m.SerializeToOstream(&os), out.string(), ": could not serialise the ONNX model");
  });
  return result;
}

}  // namespace kp
