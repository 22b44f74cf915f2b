#include "gantry/job_file.hpp"

#include <toml++/toml.h>

#include <algorithm>
#include <cmath>
#include <set>

#include "gantry/toml_reader.hpp"

namespace gantry {

namespace {

class Reader : public TomlReader {
 public:
  using TomlReader::TomlReader;

  Result<double> number(const toml::node& n, const std::string& key) const {
    if (auto v = n.value<double>()) {
      if (!std::isfinite(*v)) return error_at(&n, key, "must be a finite number");
      return *v;
    }
    return error_at(&n, key, "must be a number");
  }

  Result<std::vector<double>> numbers(const toml::node& n, const std::string& key,
                                      std::size_t expected) const {
    const toml::array* arr = n.as_array();
    if (!arr) return error_at(&n, key, "must be an array of numbers");
    std::vector<double> out;
    for (std::size_t i = 0; i < arr->size(); ++i) {
      auto v = number((*arr)[i], key + "[" + std::to_string(i) + "]");
      if (!v) return v.error();
      out.push_back(v.value());
    }
    if (expected && out.size() != expected) {
      return error_at(
          &n, key,
          "has " + std::to_string(out.size()) + " values, expected " + std::to_string(expected));
    }
    return out;
  }
};

// A limit is a positive number (symmetric) or [min, max] with min < 0 < max.
Status read_limit(const Reader& rd, const toml::node& n, const std::string& key, double& lo,
                  double& hi) {
  if (n.is_array()) {
    auto v = rd.numbers(n, key, 2);
    if (!v) return v.error();
    if (!(v.value()[0] < 0.0 && v.value()[1] > 0.0)) {
      return rd.error_at(&n, key, "[min, max] needs min < 0 < max");
    }
    lo = v.value()[0];
    hi = v.value()[1];
    return {};
  }
  auto v = rd.number(n, key);
  if (!v) return v.error();
  if (!(v.value() > 0.0)) return rd.error_at(&n, key, "must be positive");
  lo = -v.value();
  hi = v.value();
  return {};
}

Status read_axis_limits(const Reader& rd, const toml::table& t, const std::string& prefix,
                        AxisLimits& l) {
  if (auto n = t.get("velocity")) {
    if (Status s = read_limit(rd, *n, prefix + "velocity", l.v_min, l.v_max); !s) return s;
  }
  if (auto n = t.get("acceleration")) {
    if (Status s = read_limit(rd, *n, prefix + "acceleration", l.a_min, l.a_max); !s) return s;
  }
  if (auto n = t.get("jerk")) {
    if (Status s = read_limit(rd, *n, prefix + "jerk", l.j_min, l.j_max); !s) return s;
  }
  return {};
}

Status read_boundary(const Reader& rd, const toml::table& t, const std::string& name, int axes,
                     BoundaryState& b) {
  if (Status s = rd.check_keys(t, name + ".", {"velocity", "acceleration", "jerk"}); !s) return s;
  const struct {
    const char* key;
    std::vector<double>* out;
  } fields[] = {{"velocity", &b.velocity}, {"acceleration", &b.acceleration}, {"jerk", &b.jerk}};
  for (const auto& f : fields) {
    if (auto n = t.get(f.key)) {
      auto v = rd.numbers(*n, name + "." + f.key, axes);
      if (!v) return v.error();
      *f.out = v.value();
    }
  }
  return {};
}

}  // namespace

Result<Job> parse_job_file(std::string_view text, const std::string& source) {
  Reader rd(source);
  toml::table root;
  try {
    root = toml::parse(text, source);
  } catch (const toml::parse_error& e) {
    return Error{ErrorCode::kBadInput, source + ":" + std::to_string(e.source().begin.line) + ": " +
                                           std::string(e.description())};
  }
  if (Status s = rd.check_keys(root, "",
                               {"name", "method", "points", "durations", "limits", "start", "end",
                                "cycle", "options", "modes"});
      !s) {
    return s.error();
  }
  Job job;
  if (auto n = root.get("name")) {
    auto v = n->value<std::string>();
    if (!v) return rd.error_at(n, "name", "must be a string");
    job.name = *v;
  }
  if (auto n = root.get("method")) {
    auto v = n->value<std::string>();
    auto m = v ? parse_method(*v) : std::nullopt;
    if (!m) return rd.error_at(n, "method", "must be \"434\", \"445\", \"545\" or \"5455\"");
    job.request.method = *m;
  }
  const toml::node* pts = root.get("points");
  if (!pts)
    return Error{ErrorCode::kBadInput, source + ": points: missing (one [x, y, z] per via point)"};
  const toml::array* rows = pts->as_array();
  if (!rows || rows->empty())
    return rd.error_at(pts, "points", "must be a non-empty array of [x, y, z]");
  std::size_t axes = 0;
  std::vector<std::vector<double>> p;
  for (std::size_t i = 0; i < rows->size(); ++i) {
    auto row = rd.numbers((*rows)[i], "points[" + std::to_string(i) + "]", axes);
    if (!row) return row.error();
    if (row.value().empty())
      return rd.error_at(&(*rows)[i], "points", "a via point needs at least one axis");
    axes = row.value().size();
    p.push_back(row.value());
  }
  job.request.via_points.resize(static_cast<Eigen::Index>(p.size()),
                                static_cast<Eigen::Index>(axes));
  for (std::size_t i = 0; i < p.size(); ++i)
    for (std::size_t a = 0; a < axes; ++a) job.request.via_points(i, a) = p[i][a];
  const int n_axes = static_cast<int>(axes);

  if (auto n = root.get("durations")) {
    auto v = rd.numbers(*n, "durations", p.size() - 1);
    if (!v) return v.error();
    job.durations = v.value();
  }
  if (auto n = root.get("limits")) {
    const toml::table* t = n->as_table();
    if (!t) return rd.error_at(n, "limits", "must be a table");
    std::set<std::string> allowed = {"velocity", "acceleration", "jerk"};
    for (int a = 0; a < n_axes; ++a)
      allowed.insert(axis_name(a) == "x" || axis_name(a) == "y" || axis_name(a) == "z"
                         ? axis_name(a)
                         : "axis" + std::to_string(a + 1));
    if (Status s = rd.check_keys(*t, "limits.", allowed); !s) return s.error();
    AxisLimits common;
    const bool all = t->contains("velocity") && t->contains("acceleration") && t->contains("jerk");
    if (Status s = read_axis_limits(rd, *t, "limits.", common); !s) return s.error();
    job.request.limits.axes.assign(n_axes, common);
    for (int a = 0; a < n_axes; ++a) {
      const std::string key = a < 3 ? axis_name(a) : "axis" + std::to_string(a + 1);
      const toml::node* an = t->get(key);
      if (!an) {
        if (!all)
          return rd.error_at(n, "limits",
                             "velocity, acceleration and jerk must all be given for every axis "
                             "(missing for axis " +
                                 key + ")");
        continue;
      }
      const toml::table* at = an->as_table();
      if (!at) return rd.error_at(an, "limits." + key, "must be a table");
      if (Status s =
              rd.check_keys(*at, "limits." + key + ".", {"velocity", "acceleration", "jerk"});
          !s)
        return s.error();
      if (!all) {
        for (const char* q : {"velocity", "acceleration", "jerk"}) {
          if (!t->contains(q) && !at->contains(q))
            return rd.error_at(an, "limits." + key + "." + q, "missing (no common value either)");
        }
      }
      if (Status s = read_axis_limits(rd, *at, "limits." + key + ".", job.request.limits.axes[a]);
          !s)
        return s.error();
    }
    job.has_limits = true;
  }
  for (const char* end : {"start", "end"}) {
    if (auto n = root.get(end)) {
      const toml::table* t = n->as_table();
      if (!t) return rd.error_at(n, end, "must be a table");
      BoundaryState& b = std::string(end) == "start" ? job.request.start : job.request.end;
      if (Status s = read_boundary(rd, *t, end, n_axes, b); !s) return s.error();
    }
  }
  if (auto n = root.get("cycle")) {
    const toml::table* t = n->as_table();
    if (!t) return rd.error_at(n, "cycle", "must be a table");
    if (Status s = rd.check_keys(*t, "cycle.", {"repetitions", "jerk", "velocity", "acceleration"});
        !s)
      return s.error();
    if (auto r = t->get("repetitions")) {
      auto v = r->value<std::int64_t>();
      if (!v || *v < 1 || *v > 100000)
        return rd.error_at(r, "cycle.repetitions", "must be a whole number from 1 to 100000");
      job.request.repetitions = static_cast<int>(*v);
    }
    const struct {
      const char* key;
      std::vector<double>* out;
    } fields[] = {{"jerk", &job.request.cycle_jerk},
                  {"velocity", &job.request.cycle_velocity},
                  {"acceleration", &job.request.cycle_acceleration}};
    for (const auto& f : fields) {
      if (auto j = t->get(f.key)) {
        auto v = rd.numbers(*j, std::string("cycle.") + f.key, axes);
        if (!v) return v.error();
        *f.out = v.value();
      }
    }
  }
  if (auto n = root.get("options")) {
    const toml::table* t = n->as_table();
    if (!t) return rd.error_at(n, "options", "must be a table");
    if (Status s =
            rd.check_keys(*t, "options.",
                          {"max_evaluations", "virtual_points", "windowed", "windowed_budget",
                           "jerk_ramp", "residual_tolerance", "sensitivity_tolerance"});
        !s)
      return s.error();
    for (auto [key, out] :
         {std::pair{"residual_tolerance", &job.request.options.residual_tolerance},
          std::pair{"sensitivity_tolerance", &job.request.options.sensitivity_tolerance}}) {
      const toml::node* e = t->get(key);
      if (!e) continue;
      const std::string name = std::string("options.") + key;
      auto v = rd.number(*e, name);
      if (!v) return v.error();
      if (!(v.value() > 0.0)) return rd.error_at(e, name, "must be a positive length [mm]");
      *out = v.value();
    }
    if (auto e = t->get("windowed")) {
      auto v = e->value<std::string>();
      auto mode = v ? parse_windowing(*v) : std::nullopt;
      if (!mode) return rd.error_at(e, "options.windowed", "must be \"on\", \"off\" or \"auto\"");
      job.request.options.windowing = *mode;
      job.has_windowing = true;
    }
    if (auto e = t->get("windowed_budget")) {
      auto v = e->value<std::int64_t>();
      if (!e->is_integer() || !v || *v < 0 || *v > kMaxWindowedBudget)
        return rd.error_at(e, "options.windowed_budget",
                           "must be a whole number from 0 (until the search converges) to " +
                               std::to_string(kMaxWindowedBudget));
      job.request.options.max_windowed_refine_evaluations = static_cast<int>(*v);
      job.has_windowed_budget = true;
    }
    if (auto e = t->get("max_evaluations")) {
      auto v = e->value<std::int64_t>();
      if (!v || *v < 1 || *v > 100000000)
        return rd.error_at(e, "options.max_evaluations", "must be a whole number from 1 to 1e8");
      job.request.options.max_evaluations = static_cast<int>(*v);
    }
    if (auto e = t->get("virtual_points")) {
      auto v = e->value<std::int64_t>();
      if (!v || *v < 0 || *v > 16)
        return rd.error_at(e, "options.virtual_points", "must be a whole number from 0 to 16");
      job.request.options.extra_virtual_points = static_cast<int>(*v);
    }
    if (auto e = t->get("jerk_ramp")) {
      // The same bounds plan_time_optimal() checks, named here with the file's line.
      auto v = e->value<double>();
      if (!e->is_number() || !v || !std::isfinite(*v) || !(*v > 0.0) || *v > 0.25)
        return rd.error_at(e, "options.jerk_ramp", "must be a number within (0, 0.25]");
      job.request.options.jerk_ramp = *v;
      job.has_jerk_ramp = true;
    }
  }
  if (auto n = root.get("modes")) {
    // [[modes]]: structural modes whose residual vibration the timing keeps within
    // options.residual_tolerance (docs/vibration.md).
    const toml::array* arr = n->as_array();
    if (!arr || !arr->is_array_of_tables())
      return rd.error_at(n, "modes", "must be an array of tables ([[modes]])");
    const int job_axes = static_cast<int>(job.request.via_points.cols());
    for (std::size_t i = 0; i < arr->size(); ++i) {
      const toml::table& t = *(*arr)[i].as_table();
      const std::string key = "modes[" + std::to_string(i) + "]";
      if (Status s =
              rd.check_keys(t, key + ".", {"frequency", "damping", "axes", "robust", "band"});
          !s)
        return s.error();
      VibrationMode mode;
      const toml::node* f = t.get("frequency");
      if (!f) return Error{ErrorCode::kBadInput, source + ": " + key + ".frequency: missing [Hz]"};
      auto fv = rd.number(*f, key + ".frequency");
      if (!fv) return fv.error();
      if (!(fv.value() > 0.0)) return rd.error_at(f, key + ".frequency", "must be positive [Hz]");
      mode.frequency_hz = fv.value();
      const toml::node* d = t.get("damping");
      if (!d) return Error{ErrorCode::kBadInput, source + ": " + key + ".damping: missing (ratio)"};
      auto dv = rd.number(*d, key + ".damping");
      if (!dv) return dv.error();
      if (!(dv.value() >= 0.0 && dv.value() < 1.0))
        return rd.error_at(d, key + ".damping", "must be a damping ratio within [0, 1)");
      mode.damping = dv.value();
      if (const toml::node* r = t.get("robust")) {
        auto b = r->value<bool>();
        if (!r->is_boolean() || !b) return rd.error_at(r, key + ".robust", "must be true or false");
        mode.robust = *b;
      }
      if (const toml::node* w = t.get("band")) {
        auto wv = rd.number(*w, key + ".band");
        if (!wv) return wv.error();
        if (!(wv.value() > 0.0 && wv.value() < 0.5))
          return rd.error_at(w, key + ".band",
                             "must be a relative half-width within (0, 0.5): 0.1 is +-10 %");
        mode.band = wv.value();
      }
      if (const toml::node* a = t.get("axes")) {
        const toml::array* names = a->as_array();
        if (!names || names->empty())
          return rd.error_at(a, key + ".axes", "must be a non-empty array of axis names");
        for (std::size_t k = 0; k < names->size(); ++k) {
          auto name = (*names)[k].value<std::string>();
          int axis = -1;
          for (int b = 0; b < job_axes && name; ++b) {
            if (axis_name(b) == *name) axis = b;
          }
          if (axis < 0) {
            return rd.error_at(&(*names)[k], key + ".axes[" + std::to_string(k) + "]",
                               "must name one of the job's axes (x, y, z)");
          }
          if (std::find(mode.axes.begin(), mode.axes.end(), axis) != mode.axes.end())
            return rd.error_at(&(*names)[k], key + ".axes", "names axis " + *name + " twice");
          mode.axes.push_back(axis);
        }
      }
      job.request.options.suppress_modes.push_back(std::move(mode));
    }
  }
  return job;
}

}  // namespace gantry
