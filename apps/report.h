// Printing evaluation reports as a table.
#pragma once

#include "keypose/evaluate.h"

namespace kp::app {

void print_report(const EvalReport& r, const char* title);

}  // namespace kp::app
