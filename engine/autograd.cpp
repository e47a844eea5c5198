#include "engine/autograd.h"

#include "core/error.h"
#include "engine/context.h"

namespace kp {

Var make_var(Tensor value, bool requires_grad, std::string name) {
  auto v = std::make_shared<VarData>();
  v->value = std::move(value);
  v->requires_grad = requires_grad;
  v->name = std::move(name);
  return v;
}

void Tape::record(std::string op, std::vector<Var> inputs, Var output, std::function<void()> backward) {
  output->requires_grad = true;
  std::string scope;
  if (output->value.defined() && output->value.ctx().stream().profiling()) scope = output->value.ctx().stream().scope();
  nodes_.push_back({std::move(op), std::move(inputs), std::move(output), std::move(backward), std::move(scope)});
}

bool needs_grad(const Tape& tape, std::initializer_list<const Var*> vars) {
  if (!tape.enabled()) return false;
  for (const Var* v : vars)
    if (v && *v && (*v)->requires_grad) return true;
  return false;
}

ops::Out Tape::grad_of(const Var& v) {
  if (!v->grad.defined() || v->grad.shape() != v->value.shape())
    v->grad = Tensor::empty(v->value.ctx(), v->value.shape());
  const bool accumulate = v->has_grad;
  v->has_grad = true;
  return {v->grad, accumulate};
}

void Tape::backward(const Var& loss) {
  KP_REQUIRE(loss && loss->value.defined(), "backward: the loss is undefined");
  KP_REQUIRE(loss->value.numel() == 1, "backward: the loss must have one element, got shape ",
             loss->value.shape().str(), "; reduce it with sum() or mean first");
  KP_REQUIRE(loss->requires_grad, "backward: the loss does not depend on any tensor that requires a gradient");
  KP_REQUIRE(!nodes_.empty(),
             "backward: the tape has no recorded nodes; backward() consumes the tape, so run the "
             "forward again before a second backward");
  // Gradients of this pass start empty.
  for (auto& n : nodes_) {
    n.output->has_grad = false;
    for (auto& in : n.inputs) in->has_grad = false;
  }
  ops::Out seed = grad_of(loss);
  seed.t.fill(1.0f);
  // Pop each node once it has run: its closure holds what its backward saved.
  while (!nodes_.empty()) {
    Node node = std::move(nodes_.back());
    nodes_.pop_back();
    if (!node.output->has_grad) continue;
    if (node.scope.empty()) {
      node.backward();
    } else {
      const StreamScope in_layer(node.output->value.ctx().stream(), node.scope);
      node.backward();
    }
  }
}

}  // namespace kp
