// Printing evaluation reports as a table.
#pragma once

#include "keypose/evaluate.h"
#include "keypose/evaluate_find.h"
#include "keypose/evaluate_symmetric.h"

namespace kp::app {

void print_report(const EvalReport& r, const char* title);
// The found crops' metrics and the finder's own numbers (keypose eval --find).
void print_find_report(const FindReport& r, double min_score);
// A symmetric pair's spread and error by its direction in the image (keypose eval on a model with
// a symmetric pair).
void print_symmetric_bins(const std::vector<SymmetricBin>& bins, const std::vector<int>& sym);

}  // namespace kp::app
