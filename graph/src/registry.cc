#include "raillomer/graph/registry.h"

#include <cmath>
#include <set>
#include <stdexcept>

namespace raillomer {
namespace {

bool isIdentifier(const std::string& s) {
  if (s.empty()) return false;
  for (char c : s) {
    const bool ok = (c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') || c == '_';
    if (!ok) return false;
  }
  return true;
}

void validate(const FactorFamily& family) {
  const std::string where = "FactorRegistry::add: factor family '" + family.name + "'";
  if (!isIdentifier(family.name))
    throw std::invalid_argument(where + ": the name must be non-empty lower case letters, digits and '_'");
  if (family.residual_dim < 1)
    throw std::invalid_argument(where + ": residual_dim must be >= 1, got " + std::to_string(family.residual_dim));
  std::set<std::string> seen;
  for (const ParamSpec& p : family.params) {
    const std::string pw = where + ", parameter '" + p.name + "'";
    if (!isIdentifier(p.name))
      throw std::invalid_argument(pw + ": the name must be non-empty lower case letters, digits and '_'");
    if (!seen.insert(p.name).second) throw std::invalid_argument(pw + ": declared twice");
    if (p.size < 1) throw std::invalid_argument(pw + ": size must be >= 1, got " + std::to_string(p.size));
    if (std::isnan(p.min) || std::isnan(p.max) || p.min > p.max)
      throw std::invalid_argument(pw + ": needs min <= max (not NaN), got [" + std::to_string(p.min) + ", " +
                                  std::to_string(p.max) + "]");
  }
}

}  // namespace

const ParamSpec* FactorFamily::findParam(const std::string& param) const {
  for (const ParamSpec& p : params)
    if (p.name == param) return &p;
  return nullptr;
}

void FactorRegistry::add(FactorFamily family) {
  validate(family);
  if (families_.count(family.name) > 0)
    throw std::invalid_argument("FactorRegistry::add: factor family '" + family.name +
                                "' is already registered (each family registers once)");
  std::string name = family.name;
  families_.emplace(std::move(name), std::move(family));
}

const FactorFamily* FactorRegistry::find(const std::string& name) const {
  const auto it = families_.find(name);
  return it == families_.end() ? nullptr : &it->second;
}

const FactorFamily& FactorRegistry::get(const std::string& name) const {
  const FactorFamily* f = find(name);
  if (f == nullptr)
    throw std::out_of_range("FactorRegistry: no factor family '" + name + "' (registered: " +
                            (families_.empty() ? std::string("none") : namesJoined()) + ")");
  return *f;
}

std::vector<std::string> FactorRegistry::names() const {
  std::vector<std::string> out;
  out.reserve(families_.size());
  for (const auto& kv : families_) out.push_back(kv.first);
  return out;
}

std::string FactorRegistry::namesJoined(const std::string& separator) const {
  std::string out;
  for (const auto& kv : families_) {
    if (!out.empty()) out += separator;
    out += kv.first;
  }
  return out;
}

}  // namespace raillomer
