// Reverse-mode autograd. A Var is a tensor with an optional gradient; differentiable functions
// (engine/functional.h) compute on the device and, when an input requires a gradient, record a
// node on the Tape. Tape::backward(loss) walks the nodes in reverse and accumulates gradients on
// the device (first contribution overwrites, later ones add). Each node is released as soon as its
// backward has run, so an intermediate (its value, its gradient, what its node saved) is freed when
// the last node that needs it is done, and the stream reuses the memory within the same step.
#pragma once

#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "engine/ops/launch.h"
#include "engine/tensor.h"

namespace kp {

struct VarData {
  Tensor value;
  Tensor grad;  // allocated on first use and kept (parameters reuse it every step)
  bool requires_grad = false;
  bool has_grad = false;  // grad holds this backward pass's gradient
  std::string name;
};
using Var = std::shared_ptr<VarData>;

// A leaf: an input (requires_grad false) or a trainable tensor (true).
Var make_var(Tensor value, bool requires_grad = false, std::string name = {});

class Tape {
 public:
  Tape() = default;
  Tape(const Tape&) = delete;
  Tape& operator=(const Tape&) = delete;

  // Records how to send the gradient of `output` to `inputs`. Functions call this only when some
  // input requires a gradient.
  void record(std::string op, std::vector<Var> inputs, Var output, std::function<void()> backward);

  // Seeds d(loss)/d(loss) = 1 (loss must have one element) and runs the recorded nodes in
  // reverse. Inputs that need no gradient are skipped. The tape is consumed: it is empty
  // afterwards, and only vars the caller still holds keep their values and gradients.
  void backward(const Var& loss);

  // The gradient slot of v for a backward function: allocates v->grad on first use and says
  // whether to accumulate into it (v already received a contribution in this pass).
  static ops::Out grad_of(const Var& v);

  void clear() { nodes_.clear(); }
  std::size_t size() const { return nodes_.size(); }
  // Inference: functions compute but record nothing.
  void set_enabled(bool on) { enabled_ = on; }
  bool enabled() const { return enabled_; }

 private:
  struct Node {
    std::string op;
    std::vector<Var> inputs;
    Var output;
    std::function<void()> backward;
    std::string scope;  // the stream's scope at record time (profiling only): backward commands land there too
  };
  std::vector<Node> nodes_;
  bool enabled_ = true;
};

// True when the tape records and any of the vars requires a gradient.
bool needs_grad(const Tape& tape, std::initializer_list<const Var*> vars);

}  // namespace kp
