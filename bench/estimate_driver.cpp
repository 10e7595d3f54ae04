// Deterministic driver for callgrind instruction counts of one estimation step (bench_estimate.cpp's case,
// case_one.hpp): `estimate_driver N [COLD]` estimates case 1's last step N times, each from the estimator
// that has estimated the six steps before (COLD = 1: from a new estimator), and prints the last estimate's
// status, cost, forward solves, Ceres iterations and contact magnitudes to 17 digits. Instructions per step:
// (count at N = 11 minus count at N = 1) / 10, collecting in contactrod::Estimator::step.
#include <algorithm>
#include <cstdio>
#include <cstdlib>

#include "case_one.hpp"

using namespace contactrod;

int main(int argc, char** argv) {
  const int n = std::max(1, argc > 1 ? std::atoi(argv[1]) : 1);
  const bool cold = argc > 2 && std::atoi(argv[2]) != 0;
  const bench::CaseOne& c = bench::caseOne();
  Estimator prepared(c.robot, {}, c.list, c.contact, c.setup);
  if (!cold)
    for (int i = 0; i < bench::kStep; ++i) prepared.step(c.steps[i], i);
  StepEstimate est;
  for (int i = 0; i < n; ++i) {
    Estimator e = cold ? Estimator(c.robot, {}, c.list, c.contact, c.setup) : prepared;
    est = e.step(c.steps[bench::kStep], bench::kStep);
  }
  std::printf("%s cost %.17g solves %d iterations %d", toString(est.status), est.cost, est.forward_solves,
              est.iterations);
  for (const WallContact& wc : est.solution.contacts) std::printf(" %s %.17g", wc.id.c_str(), wc.magnitude);
  std::printf("\n");
  return est.status == EstimateStatus::Converged ? 0 : 1;
}
