#pragma once
// The vector theta of the quantities one estimation step estimates (MODEL.md §8), and how each enters the
// model: theta maps to a load case (tensions, friction, stiffness scale, free loads as point loads) and to
// the Jet seeds that differentiate the shooting pass with respect to it. Adding a kind of uncertain
// quantity means one more Kind here plus its apply/seed lines.
#include <string>
#include <vector>

#include "contactrod/solver/estimation.hpp"
#include "contactrod/solver/shooting.hpp"

namespace contactrod {

class UncertainParameters {
 public:
  enum class Kind { Tension, Friction, StiffnessScale, LoadMagnitude, LoadForce, LoadLocation };
  struct Entry {
    Kind kind = Kind::Tension;
    std::string name;
    int index = 0;  ///< cable (Tension), free load (Load*)
    int axis = 0;   ///< LoadForce: world axis of the component
    double initial = 0.0;
    std::optional<Prior> prior;  ///< with a sigma: a residual (theta - mean) / sigma
    double lower = -1e300, upper = 1e300;
  };

  /// The quantities of step `step`: friction and stiffness scale with `friction`/`stiffness` as priors
  /// (the setup's, or the posterior carried from the step before), the tensions around their measured
  /// values, and the free loads that act in this step.
  UncertainParameters(const EstimationSetup& setup, const std::optional<Prior>& friction,
                      const std::optional<Prior>& stiffness, const StepMeasurement& measurement, int step);

  int size() const { return static_cast<int>(entries_.size()); }
  const std::vector<Entry>& entries() const { return entries_; }
  const std::vector<const FreeLoad*>& freeLoads() const { return free_loads_; }
  std::vector<double> initial() const;

  /// The measured load case with theta applied; free loads are appended after the known point loads.
  LoadCase apply(const double* theta) const;
  /// Index in LoadCase::point_loads of free load j.
  int pointLoadIndex(int j) const { return known_loads_ + j; }
  /// Jet seeds with slot k = theta_k (ForwardSolver::sensitivity).
  ParameterSeeds seeds() const;
  /// Index of the entry of this kind and index, or -1.
  int find(Kind kind, int index, int axis = 0) const;

 private:
  void addFreeLoad(const FreeLoad& load, int j);
  std::vector<Entry> entries_;
  std::vector<const FreeLoad*> free_loads_;
  LoadCase measured_;
  int known_loads_ = 0;
};

}  // namespace contactrod
