// Printing evaluation reports as a table.
#pragma once

#include "keypose/evaluate.h"
#include "keypose/evaluate_find.h"

namespace kp::app {

void print_report(const EvalReport& r, const char* title);
// The found crops' metrics and the finder's own numbers (keypose eval --find).
void print_find_report(const FindReport& r, double min_score);

}  // namespace kp::app
