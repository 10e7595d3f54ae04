#include "contactrod/solver/uncertain_parameters.hpp"

#include <algorithm>

namespace contactrod {
namespace {

UncertainParameters::Entry entry(UncertainParameters::Kind kind, std::string name, int index = 0, int axis = 0) {
  UncertainParameters::Entry e;
  e.kind = kind;
  e.name = std::move(name);
  e.index = index;
  e.axis = axis;
  return e;
}

}  // namespace

bool FreeLoad::actsIn(int step) const { return steps.empty() || std::count(steps.begin(), steps.end(), step) > 0; }

UncertainParameters::UncertainParameters(const EstimationSetup& setup, const std::optional<Prior>& friction,
                                         const std::optional<Prior>& stiffness, const StepMeasurement& m,
                                         int step)
    : measured_(m.loads), known_loads_(static_cast<int>(m.loads.point_loads.size())) {
  if (setup.tension_uncertain)
    for (std::size_t c = 0; c < m.loads.tensions.size(); ++c) {
      const double sigma = c < m.tension_sigma.size() ? m.tension_sigma[c] : 0.0;
      if (!(sigma > 0.0)) continue;  // a tension known exactly is not estimated
      Entry e = entry(Kind::Tension, "tension[" + std::to_string(c) + "]", static_cast<int>(c));
      e.initial = m.loads.tensions[c];
      e.prior = Prior{m.loads.tensions[c], sigma, 0.0, 1e300};
      e.lower = 0.0;
      entries_.push_back(e);
    }
  if (friction) {
    Entry e = entry(Kind::Friction, "friction");
    e.initial = friction->mean;
    e.prior = *friction;
    e.lower = std::max(0.0, friction->lower);
    e.upper = friction->upper;
    entries_.push_back(e);
  }
  if (stiffness) {
    Entry e = entry(Kind::StiffnessScale, "stiffness_scale");
    e.initial = stiffness->mean;
    e.prior = *stiffness;
    e.lower = std::max(1e-3, stiffness->lower);
    e.upper = stiffness->upper;
    entries_.push_back(e);
  }
  for (const FreeLoad& load : setup.free_loads)
    if (load.actsIn(step)) {
      addFreeLoad(load, static_cast<int>(free_loads_.size()));
      free_loads_.push_back(&load);
    }
  for (Entry& e : entries_) e.initial = std::clamp(e.initial, e.lower, e.upper);
}

void UncertainParameters::addFreeLoad(const FreeLoad& load, int j) {
  // Regularising prior N(0, sigma^2) on the magnitude (MODEL.md §8, minimum force), on each component for a
  // free force vector (the same isotropic Gaussian).
  std::optional<Prior> regulariser;
  if (load.magnitude_sigma > 0.0) regulariser = Prior{0.0, load.magnitude_sigma};
  // Started away from zero so that the location has a derivative: half the prior sigma, or 50 mN.
  const double start = load.magnitude_sigma > 0.0 ? 0.5 * load.magnitude_sigma : 0.05;
  if (load.direction) {
    Entry e = entry(Kind::LoadMagnitude, load.id + ".magnitude", j);
    e.initial = start;
    e.prior = regulariser;
    e.lower = 0.0;
    entries_.push_back(e);
  } else {
    for (int axis = 0; axis < 3; ++axis) {
      Entry e = entry(Kind::LoadForce, load.id + ".force[" + std::to_string(axis) + "]", j, axis);
      e.initial = axis == 0 ? start : 0.0;
      e.prior = regulariser;
      entries_.push_back(e);
    }
  }
  if (load.s_max > load.s_min) {
    Entry e = entry(Kind::LoadLocation, load.id + ".location", j);
    e.initial = 0.5 * (load.s_min + load.s_max);
    e.lower = load.s_min;
    e.upper = load.s_max;
    entries_.push_back(e);
  }
}

std::vector<double> UncertainParameters::initial() const {
  std::vector<double> theta;
  for (const Entry& e : entries_) theta.push_back(e.initial);
  return theta;
}

LoadCase UncertainParameters::apply(const double* theta) const {
  LoadCase lc = measured_;
  for (std::size_t j = 0; j < free_loads_.size(); ++j) {
    const FreeLoad& load = *free_loads_[j];
    lc.point_loads.push_back(PointLoad{load.s_min, Vec3::Zero()});
  }
  for (std::size_t k = 0; k < entries_.size(); ++k) {
    const Entry& e = entries_[k];
    const double x = theta[k];
    switch (e.kind) {
      case Kind::Tension: lc.tensions[e.index] = x; break;
      case Kind::Friction: lc.friction = x; break;
      case Kind::StiffnessScale: lc.stiffness_scale = x; break;
      case Kind::LoadMagnitude: lc.point_loads[pointLoadIndex(e.index)].force = x * *free_loads_[e.index]->direction; break;
      case Kind::LoadForce: lc.point_loads[pointLoadIndex(e.index)].force[e.axis] = x; break;
      case Kind::LoadLocation: lc.point_loads[pointLoadIndex(e.index)].s = x; break;
    }
  }
  return lc;
}

ParameterSeeds UncertainParameters::seeds() const {
  ParameterSeeds seeds;
  seeds.tension.assign(measured_.tensions.size(), -1);
  for (std::size_t k = 0; k < entries_.size(); ++k) {
    const Entry& e = entries_[k];
    const int slot = static_cast<int>(k);
    switch (e.kind) {
      case Kind::Tension: seeds.tension[e.index] = slot; break;
      case Kind::Friction: seeds.friction = slot; break;
      case Kind::StiffnessScale: seeds.stiffness_scale = slot; break;
      case Kind::LoadMagnitude:
        seeds.load_force.push_back({pointLoadIndex(e.index), slot, *free_loads_[e.index]->direction});
        break;
      case Kind::LoadForce: seeds.load_force.push_back({pointLoadIndex(e.index), slot, Vec3::Unit(e.axis)}); break;
      case Kind::LoadLocation: seeds.load_location.push_back({pointLoadIndex(e.index), slot}); break;
    }
  }
  return seeds;
}

int UncertainParameters::find(Kind kind, int index, int axis) const {
  for (std::size_t k = 0; k < entries_.size(); ++k)
    if (entries_[k].kind == kind && entries_[k].index == index && (kind != Kind::LoadForce || entries_[k].axis == axis))
      return static_cast<int>(k);
  return -1;
}

}  // namespace contactrod
