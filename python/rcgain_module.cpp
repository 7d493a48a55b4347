// Python module `rcgain` (for /usr/bin/python3): the library's main entry points, with results as
// plain Python objects (lists, dicts parsed from the tool's JSON), so it embeds in design
// scripts without any further dependency.
#include <algorithm>
#include <cmath>
#include <optional>

#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include "rcgain/gains_json.hpp"
#include "rcgain/batch.hpp"
#include "rcgain/json_field.hpp"
#include "rcgain/bounds.hpp"
#include "rcgain/bounds_json.hpp"
#include "rcgain/io.hpp"
#include "rcgain/certificate.hpp"
#include "rcgain/controller.hpp"
#include "rcgain/gainset.hpp"
#include "rcgain/mujoco_plant.hpp"
#include "rcgain/verify.hpp"
#include "rcgain/dynamics.hpp"
#include "rcgain/error.hpp"
#include "rcgain/case_simulation.hpp"
#include "rcgain/simulate.hpp"
#include "rcgain/tune.hpp"

namespace py = pybind11;

namespace {

py::object to_python(const nlohmann::json& j) { return py::module_::import("json").attr("loads")(rcgain::dump_json(j)); }

std::vector<std::vector<double>> square(const std::vector<double>& v, int n) {
  std::vector<std::vector<double>> m(n, std::vector<double>(n));
  for (int i = 0; i < n; ++i)
    for (int k = 0; k < n; ++k) m[i][k] = v[i * n + k];
  return m;
}

// Arguments are taken as Python objects and converted here, so that a wrong type names the
// argument and the type expected (pybind11's own conversion says "incompatible function
// arguments" and lists the signatures, or "Unable to cast Python instance to C++ type").

std::string type_name(const py::handle& h) { return py::str(py::type::of(h).attr("__name__")).cast<std::string>(); }

[[noreturn]] void wrong_type(const std::string& arg, const char* expected, const py::handle& h) {
  throw py::type_error(arg + " must be " + expected + ", not " + type_name(h));
}

/// A number: int or float (numpy scalars included), not bool.
double as_float(const py::handle& h, const std::string& arg) {
  if (py::isinstance<py::bool_>(h) || !(py::isinstance<py::float_>(h) || py::isinstance<py::int_>(h) || py::hasattr(h, "__float__")) ||
      py::isinstance<py::str>(h))
    wrong_type(arg, "a number", h);
  return py::float_(py::reinterpret_borrow<py::object>(h)).cast<double>();
}

int as_int(const py::handle& h, const std::string& arg) {
  if (py::isinstance<py::bool_>(h) || !py::hasattr(h, "__index__")) wrong_type(arg, "an int", h);
  const long long v = py::int_(py::reinterpret_borrow<py::object>(h)).cast<long long>();
  if (v < -(1LL << 30) || v > (1LL << 30)) throw py::value_error(arg + " is out of range");
  return static_cast<int>(v);
}

bool as_bool(const py::handle& h, const std::string& arg) {
  if (!py::isinstance<py::bool_>(h)) wrong_type(arg, "a bool", h);
  return h.cast<bool>();
}

std::string as_str(const py::handle& h, const std::string& arg) {
  if (!py::isinstance<py::str>(h)) wrong_type(arg, "a str", h);
  return h.cast<std::string>();
}

/// A file name: str or os.PathLike (`expected` says what else the argument may be).
std::string as_path(const py::handle& h, const std::string& arg, const char* expected = "a file path (str or os.PathLike)") {
  if (!py::isinstance<py::str>(h) && !py::hasattr(h, "__fspath__")) wrong_type(arg, expected, h);
  py::object p = py::module_::import("os").attr("fspath")(h);
  if (!py::isinstance<py::str>(p)) wrong_type(arg, expected, h);
  return p.cast<std::string>();
}

/// Refuses a non-finite element of `v`, naming it (arg[i]).
void require_finite(const std::vector<double>& v, const char* arg, const char* consequence = "") {
  for (std::size_t i = 0; i < v.size(); ++i)
    if (!std::isfinite(v[i])) throw py::value_error(std::string(arg) + "[" + std::to_string(i) + "] is not finite" + consequence);
}

/// A sequence of numbers (list, tuple, numpy array), each element checked and named.
std::vector<double> as_floats(const py::handle& h, const std::string& arg) {
  if (py::isinstance<py::str>(h) || py::isinstance<py::dict>(h) || !py::hasattr(h, "__len__") || !py::hasattr(h, "__iter__"))
    wrong_type(arg, "a sequence of numbers", h);
  std::vector<double> v;
  std::size_t i = 0;
  for (const py::handle& x : h) v.push_back(as_float(x, arg + "[" + std::to_string(i++) + "]"));
  return v;
}

const rcgain::Robot& as_robot(const py::handle& h, const std::string& arg) {
  if (!py::isinstance<rcgain::Robot>(h)) wrong_type(arg, "a Robot (from rcgain.load_robot)", h);
  return h.cast<const rcgain::Robot&>();
}

/// A Python value (dicts, lists, tuples, numbers, str, bool, None; numpy arrays and scalars) as
/// JSON, every element checked where it stands: a NaN or inf, a key that is not a string or a
/// value JSON cannot hold is an InputError naming `where` and the JSON pointer, as a file would
/// be. The same nesting limit as the files' (json_field.hpp).
nlohmann::json json_of(const py::handle& h, const std::string& where, const std::string& pointer = "", int depth = 0) {
  if (depth > rcgain::kMaxJsonDepth)
    throw rcgain::InputError(where, pointer.substr(0, 40) + "...", "nested deeper than " + std::to_string(rcgain::kMaxJsonDepth) + " levels");
  if (h.is_none()) return nullptr;
  if (py::isinstance<py::bool_>(h)) return h.cast<bool>();
  if (py::isinstance<py::int_>(h)) {
    try {
      return h.cast<long long>();
    } catch (const py::cast_error&) {
      return py::float_(py::reinterpret_borrow<py::object>(h)).cast<double>();
    }
  }
  if (py::isinstance<py::float_>(h)) {
    const double v = h.cast<double>();
    if (!std::isfinite(v)) throw rcgain::InputError(where, pointer, "must be a finite number, not " + py::repr(h).cast<std::string>());
    return v;
  }
  if (py::isinstance<py::str>(h)) return h.cast<std::string>();
  if (py::isinstance<py::dict>(h)) {
    nlohmann::json o = nlohmann::json::object();
    for (const auto& kv : py::reinterpret_borrow<py::dict>(h)) {
      if (!py::isinstance<py::str>(kv.first))
        throw rcgain::InputError(where, pointer, "keys must be strings, not " + type_name(kv.first) + " " + py::repr(kv.first).cast<std::string>());
      const std::string key = kv.first.cast<std::string>();
      o[key] = json_of(kv.second, where, pointer + "/" + rcgain::pointer_escape(key), depth + 1);
    }
    return o;
  }
  if (py::isinstance<py::list>(h) || py::isinstance<py::tuple>(h)) {
    nlohmann::json a = nlohmann::json::array();
    std::size_t i = 0;
    for (const py::handle& x : h) a.push_back(json_of(x, where, pointer + "/" + std::to_string(i++), depth + 1));
    return a;
  }
  if (py::hasattr(h, "tolist")) return json_of(h.attr("tolist")(), where, pointer, depth);  // numpy arrays and scalars
  throw rcgain::InputError(where, pointer, "a " + type_name(h) + " cannot be written in the case's JSON");
}

double checked_rate(const py::object& rate) {
  const double r = as_float(rate, "rate");
  if (!(r >= 0) || !(r <= 1e6)) throw py::value_error("rate must be in [0, 1e6] Hz (0: continuous)");
  return r;
}

void check_size(const std::vector<double>& v, int n, const char* what) {
  if (static_cast<int>(v.size()) != n) throw py::value_error(std::string(what) + ": expected " + std::to_string(n) + " values");
}

/// Each robot warning as a Python UserWarning (an error where the warnings filter says so).
void emit_warnings(const rcgain::Robot& r) {
  for (const auto& w : r.warnings)
    if (PyErr_WarnEx(PyExc_UserWarning, w.message().c_str(), 1) != 0) throw py::error_already_set();
}

/// A case given as a file path, or as a dict in the case schema (built in code: relative file
/// names resolve against the working directory, errors point into the dict as "<dict>").
rcgain::Case read_case(const py::object& spec, bool strict) {
  rcgain::Case c;
  if (py::isinstance<py::dict>(spec)) {
    c = rcgain::case_from_json(json_of(spec, "<dict>"), "<dict>", "", {strict});
  } else {
    c = rcgain::load_case(as_path(spec, "case", "a file path (str or os.PathLike) or a dict in the case schema"), {strict});
  }
  emit_warnings(c.robot);
  return c;
}

/// A gain set or case file (its gains), or a case dict.
rcgain::CaseAndGains read_case_or_gainset(const py::object& spec, bool strict) {
  if (!py::isinstance<py::dict>(spec)) {
    rcgain::CaseAndGains cg = rcgain::load_case_or_gainset(
        as_path(spec, "case", "a gain set or case file path (str or os.PathLike) or a case dict"), false, {strict});
    emit_warnings(cg.c.robot);
    return cg;
  }
  rcgain::CaseAndGains cg;
  cg.c = read_case(spec, strict);
  cg.gains = cg.c.gains;
  return cg;
}

}  // namespace

PYBIND11_MODULE(rcgain, m) {
  m.doc() = "rcgain: certified gain tuning for passive finite-dimensional repetitive control (Kasac et al. 2008)";
  py::register_exception<rcgain::InputError>(m, "InputError", PyExc_ValueError);
  py::register_exception<rcgain::UncertifiedGains>(m, "UncertifiedError", PyExc_RuntimeError);
  // tune's failure: RuntimeError with .diagnosis (the necessary conditions and remedies, as the gain
  // set's "diagnosis") and .closest_attempt (the gain set tune would write, status "failed", or None)
  m.attr("TuneError") = py::reinterpret_steal<py::object>(PyErr_NewException("rcgain.TuneError", PyExc_RuntimeError, nullptr));

  py::class_<rcgain::RepetitiveController>(m, "Controller",
                                           "The repetitive controller (11)-(13) at a fixed sample time, torque held "
                                           "between samples (controller.hpp)")
      .def(py::init([](const py::object& spec, const py::object& sample_time, const py::object& law_arg,
                       const py::object& clamp_arg, const py::object& strict, const py::object& allow_uncertified) {
             const std::string law = as_str(law_arg, "law");
             const bool clamp = as_bool(clamp_arg, "clamp");
             if (law != "rc" && law != "pid") throw py::value_error("law must be 'rc' or 'pid', not '" + law + "'");
             rcgain::CaseAndGains cg = read_case_or_gainset(spec, as_bool(strict, "strict"));
             rcgain::require_certified(cg, as_bool(allow_uncertified, "allow_uncertified"));
             rcgain::ControllerOptions o;
             o.law = law == "pid" ? rcgain::Law::PID : rcgain::Law::Repetitive;
             if (!sample_time.is_none()) {
               o.sample_time = as_float(sample_time, "sample_time");
               if (!(o.sample_time > 0) || !std::isfinite(o.sample_time))
                 throw py::value_error("sample_time must be positive and finite");
             } else if (cg.c.control_rate > 0) {
               o.sample_time = 1 / cg.c.control_rate;
             } else {
               throw rcgain::InputError(cg.c.file, "/control/rate", "no control rate: the case names none and no sample_time was given");
             }
             if (clamp)
               for (const auto& j : cg.c.robot.joints) o.torque_limits.push_back(j.torque_limit ? *j.torque_limit : INFINITY);
             return rcgain::RepetitiveController(cg.gains, cg.c.reference, o);
           }),
           py::arg("case"), py::arg("sample_time") = py::none(), py::arg("law") = "rc", py::arg("clamp") = false,
           py::arg("strict") = false, py::arg("allow_uncertified") = false,
           "case: a gain set or case file, or a case dict; sample_time: s (default: 1 / the case's control rate). The "
           "gains are certified again from the constants; uncertified gains (or a gain set whose status is not "
           "'certified') raise UncertifiedError unless allow_uncertified")
      .def(
          "update",
          [](rcgain::RepetitiveController& c, const py::object& q_arg, const py::object& qd_arg) {
            const std::vector<double> q = as_floats(q_arg, "q"), qd = as_floats(qd_arg, "qd");
            check_size(q, c.dof(), "q");
            check_size(qd, c.dof(), "qd");
            // the controller refuses a non-finite measurement, or one whose torque or next state
            // overflows, and stays as it was (controller.hpp); the element is named here
            require_finite(q, "q", ": the controller's state is left as it was");
            require_finite(qd, "qd", ": the controller's state is left as it was");
            const double* u = c.update(q.data(), qd.data());
            if (u == nullptr)
              throw py::value_error("the torque or the controller's next state for this q, qd is not finite (a measurement "
                                    "this large overflows): the controller's state is left as it was");
            return std::vector<double>(u, u + c.dof());
          },
          py::arg("q"), py::arg("qd"),
          "u for the measured q, qd at the next sample; advances one sample. A measurement that is not finite, or whose "
          "torque is not, raises ValueError and leaves the controller as it was.")
      .def("reset",
           [](rcgain::RepetitiveController& c, const py::object& t0_arg) {
             const double t0 = as_float(t0_arg, "t0");
             if (!std::isfinite(t0)) throw py::value_error("t0 must be finite");
             c.reset(t0);
           },
           py::arg("t0") = 0.0)
      .def_property_readonly("time", &rcgain::RepetitiveController::time)
      .def_property_readonly("sample_time", &rcgain::RepetitiveController::sample_time)
      .def_property_readonly("samples", &rcgain::RepetitiveController::samples)
      .def_property_readonly("memory", &rcgain::RepetitiveController::memory)
      .def_property_readonly("z0", &rcgain::RepetitiveController::z0)
      .def_property_readonly("z", &rcgain::RepetitiveController::z)
      .def_property_readonly("zd", &rcgain::RepetitiveController::zd);

  m.def(
      "verify",
      [](const py::object& spec, const py::object& rate, const py::object& agreement, const py::object& l2,
         const py::object& constants_arg, const py::object& strict, const py::object& allow_uncertified,
         const py::object& plant_arg, const py::object& mujoco_timestep, const py::object& mujoco_integrator) {
        const std::string constants = as_str(constants_arg, "constants");
        if (constants != "reported" && constants != "certified")
          throw py::value_error("constants must be 'certified' or 'reported'");
        rcgain::VerifyOptions vo;
        const std::string plant = as_str(plant_arg, "plant");
        if (plant != "rcgain" && plant != "mujoco") throw py::value_error("plant must be 'rcgain' or 'mujoco'");
        if (plant == "mujoco") {
          std::string why;
          if (!rcgain::mujoco_available(&why)) throw py::value_error("plant='mujoco': MuJoCo is not available: " + why);
          vo.plant = rcgain::Plant::MuJoCo;
          vo.mujoco.timestep = as_float(mujoco_timestep, "mujoco_timestep");
          if (!vo.mujoco.is_valid()) throw py::value_error("mujoco_timestep must be 0 (automatic) or at least 1e-7 s");
          if (!rcgain::mujoco_integrator_from_name(as_str(mujoco_integrator, "mujoco_integrator"), &vo.mujoco.integrator))
            throw py::value_error("mujoco_integrator must be 'rk4', 'euler' or 'implicit'");
        }
        vo.check_agreement = as_bool(agreement, "agreement");
        vo.measure_l2 = as_bool(l2, "l2");
        const bool allow = as_bool(allow_uncertified, "allow_uncertified");
        if (!rate.is_none()) vo.control_rate = checked_rate(rate);
        rcgain::CaseAndGains cg = read_case_or_gainset(spec, as_bool(strict, "strict"));
        if (!allow) rcgain::refuse_recorded_failure(cg, "allow_uncertified=True");
        // the gains certified again from the constants (the gain set's bounds file, else the case's)
        vo.certify_options = rcgain::recertify_options(cg);
        vo.certify_options->source = constants == "reported" ? rcgain::ConstantsSource::Reported : rcgain::ConstantsSource::Certified;
        rcgain::VerifyReport r = [&] {
          py::gil_scoped_release release;
          return rcgain::verify(cg.c, cg.gains, vo);
        }();
        r.certification.take_record(cg);
        return to_python(rcgain::verify_json(r));
      },
      py::arg("case"), py::arg("rate") = py::none(), py::arg("agreement") = true, py::arg("l2") = true,
      py::arg("constants") = "certified", py::arg("strict") = false, py::arg("allow_uncertified") = false,
      py::arg("plant") = "rcgain", py::arg("mujoco_timestep") = 0.0, py::arg("mujoco_integrator") = "rk4",
      "Verifies a case's gains (case: file path, gain set file, or dict) as rcgain verify --json reports it: the gains "
      "certified again from the constants (pass is false when they are not), then simulated; rate in Hz (0: continuous; "
      "None: the case's); l2: measure the L2 gain against the gamma certified now. A gain set whose status is not "
      "'certified' raises UncertifiedError unless allow_uncertified. plant='mujoco' simulates in MuJoCo beside rcgain's run "
      "(mujoco_timestep: 0 the longest <= 1e-4 s dividing the control period; mujoco_integrator rk4, euler or implicit).");

  m.def(
      "mujoco_friction_probe",
      [](const py::object& fc, const py::object& inertia, const py::object& ratios, const py::object& seconds,
         const py::object& timestep, const py::object& integrator) {
        std::string why;
        if (!rcgain::mujoco_available(&why)) throw py::value_error("MuJoCo is not available: " + why);
        const double f = as_float(fc, "fc"), I = as_float(inertia, "inertia"), T = as_float(seconds, "seconds"),
                     h = as_float(timestep, "timestep");
        if (!(f > 0) || !(I > 0) || !(T > 0) || !(h >= 1e-7) || !(T / h <= 1e8))
          throw py::value_error("fc, inertia, seconds must be positive, timestep at least 1e-7 s and seconds / timestep <= 1e8");
        rcgain::MujocoIntegrator k;
        if (!rcgain::mujoco_integrator_from_name(as_str(integrator, "integrator"), &k))
          throw py::value_error("integrator must be 'rk4', 'euler' or 'implicit'");
        py::list out;
        for (const rcgain::FrictionProbe& p : rcgain::mujoco_friction_probe(f, I, as_floats(ratios, "ratios"), T, h, k)) {
          py::dict d;
          d["ratio"] = p.ratio;
          d["final_velocity"] = p.final_velocity;
          d["exact_velocity"] = p.exact_velocity;
          d["friction_force"] = p.friction_force;
          out.append(d);
        }
        return out;
      },
      py::arg("fc"), py::arg("inertia"), py::arg("ratios"), py::arg("seconds") = 1.0, py::arg("timestep") = 1e-4,
      py::arg("integrator") = "rk4",
      "MuJoCo's frictionloss against the exact sign law on one joint: the torque ratio*fc held from rest for seconds; "
      "a list of {ratio, final_velocity, exact_velocity, friction_force}.");

  py::class_<rcgain::Robot>(m, "Robot")
      .def_readonly("name", &rcgain::Robot::name)
      .def_property_readonly("dof", &rcgain::Robot::dof)
      .def_property_readonly("warnings",
                             [](const rcgain::Robot& r) {
                               std::vector<std::string> w;
                               for (const auto& x : r.warnings) w.push_back(x.message());
                               return w;
                             })
      .def_property_readonly("torque_limits",
                             [](const rcgain::Robot& r) {
                               std::vector<double> t;
                               for (const auto& j : r.joints) t.push_back(j.torque_limit ? *j.torque_limit : INFINITY);
                               return t;
                             })
      .def_property_readonly("viscous",
                             [](const rcgain::Robot& r) {
                               std::vector<double> v;
                               for (const auto& j : r.joints) v.push_back(j.viscous);
                               return v;
                             })
      .def_property_readonly("coulomb", [](const rcgain::Robot& r) {
        std::vector<double> v;
        for (const auto& j : r.joints) v.push_back(j.coulomb);
        return v;
      });
  m.def(
      "load_robot",
      [](const py::object& path, const py::object& strict) {
        rcgain::Robot r = rcgain::load_robot(as_path(path, "path"), {as_bool(strict, "strict")});
        emit_warnings(r);
        return r;
      },
      py::arg("path"), py::arg("strict") = false,
      "Reads a robot (DH JSON or URDF). Caveats (an inertia violating the triangle inequality) are UserWarnings, "
      "InputError with strict=True.");
  m.def(
      "dynamics",
      [](const py::object& robot, const py::object& q_arg, const py::object& qd_arg) {
        const rcgain::Robot& r = as_robot(robot, "robot");
        const std::vector<double> q = as_floats(q_arg, "q");
        std::vector<double> qd = qd_arg.is_none() ? std::vector<double>{} : as_floats(qd_arg, "qd");
        const int n = r.dof();
        if (qd.empty()) qd.assign(n, 0.0);
        check_size(q, n, "q");
        check_size(qd, n, "qd");
        rcgain::Model model = rcgain::build_model(r);
        rcgain::Data data(n);
        require_finite(q, "q");
        require_finite(qd, "qd");
        rcgain::dynamics_terms(model, data, q.data(), qd.data());
        for (const auto* v : {&data.M, &data.tau, &data.g})
          for (double x : *v)
            if (!std::isfinite(x)) throw py::value_error("M(q), C(q, qd)qd or g(q) is not finite at this state: it overflows double range");
        py::dict d;
        d["M"] = square(data.M, n);
        d["C_qd"] = data.tau;
        d["g"] = data.g;
        return d;
      },
      py::arg("robot"), py::arg("q"), py::arg("qd") = py::none(),
      "M(q), C(q, qd) qd and g(q) as {'M', 'C_qd', 'g'}.");
  m.def(
      "bounds",
      [](const py::object& robot, const py::object& tol_arg, const py::object& max_seconds_arg, const py::object& method_arg,
         const py::object& lambda_min_tol_arg, const py::object& form_arg, const py::object& scale_arg) {
        const rcgain::Robot& r = as_robot(robot, "robot");
        const double tol = as_float(tol_arg, "tol"), max_seconds = as_float(max_seconds_arg, "max_seconds");
        const double lambda_min_tol = as_float(lambda_min_tol_arg, "lambda_min_tol");
        const std::string method = as_str(method_arg, "method"), form = as_str(form_arg, "form");
        const std::vector<double> scale = scale_arg.is_none() ? std::vector<double>{} : as_floats(scale_arg, "scale");
        rcgain::BoundsOptions o;
        if (form != "norm" && form != "paper") throw py::value_error("form must be 'norm' or 'paper'");
        o.form = rcgain::bound_form_from_string(form);
        if (!scale.empty()) {
          if (static_cast<int>(scale.size()) != r.dof()) throw py::value_error("scale needs one value per joint");
          try {
            o.coordinates = rcgain::explicit_coordinates(scale);
          } catch (const std::invalid_argument& e) {
            throw py::value_error(e.what());
          }
        }
        if (lambda_min_tol != 0) o.lambda_min_tolerance = lambda_min_tol;  // validated by compute_bounds
        if (method != "trig" && method != "dynamics") throw py::value_error("method must be 'trig' or 'dynamics'");
        o.method = method == "dynamics" ? rcgain::BoundMethod::IntervalDynamics : rcgain::BoundMethod::Trigonometric;
        o.tolerance = tol;  // validated by compute_bounds (ValueError outside [1e-12, 1], NaN included)
        if (!(max_seconds >= 0)) throw py::value_error("max_seconds must be >= 0 (0: no limit)");
        if (max_seconds > 0) o.max_seconds = max_seconds;
        rcgain::BoundsReport rep = [&] {
          py::gil_scoped_release release;
          return rcgain::compute_bounds(r, o);
        }();
        return to_python(rcgain::bounds_json(r, rcgain::read_file(r.source), rep)["constants"]);
      },
      py::arg("robot"), py::arg("tol") = 1e-6, py::arg("max_seconds") = 0.0, py::arg("method") = "trig",
      py::arg("lambda_min_tol") = 0.0, py::arg("form") = "norm", py::arg("scale") = py::none(),
      "Certified kg, kM, kc1, kc2, lambda_max_M (upper bounds) and lambda_min_M (lower bound); form 'norm' (default: "
      "Frobenius norms of dg/dq, dM/dq, c, dc/dq) or 'paper' (n^k times the largest entry, the paper's (8)-(9)), "
      "named in each constant's 'form' and 'definition'; scale = [s_1, ..., s_n]: the constants of the model in "
      "x = S^-1 q (S M S, S g; docs/coordinates.md). lambda_min_tol = 0 "
      "(default): only M(q) > 0 is proven (all the certificate needs) and lambda_min_M's lower bound is min Jm G^2; "
      "> 0: lambda_min_M searched to that tolerance.");
  m.def(
      "certify",
      [](const py::object& case_file, const py::object& constants_arg, const py::object& strict) {
        const std::string constants = as_str(constants_arg, "constants");
        rcgain::Case c = read_case(case_file, as_bool(strict, "strict"));
        rcgain::CertifyOptions o = rcgain::case_certify_options(c);  // the case's bounds file, if it names one
        if (constants == "reported") o.source = rcgain::ConstantsSource::Reported;
        else if (constants != "certified") throw py::value_error("constants must be 'certified' or 'reported'");
        rcgain::Certificate cert = [&] {
          py::gil_scoped_release release;
          return rcgain::certify(c, o);
        }();
        return to_python(rcgain::certificate_json(c, cert));
      },
      py::arg("case"), py::arg("constants") = "certified", py::arg("strict") = false, "The certificate of a case's gains, as rcgain certify --json writes it.");
  m.def(
      "simulate",
      [](const py::object& case_file, const py::object& controller_arg, const py::object& friction_arg,
         const py::object& integrator_arg, const py::object& strict, const py::object& rate) {
        const std::string controller = as_str(controller_arg, "controller"), friction = as_str(friction_arg, "friction");
        const std::string integrator = as_str(integrator_arg, "integrator");
        rcgain::Case c = read_case(case_file, as_bool(strict, "strict"));
        rcgain::CaseSimulation cs = rcgain::case_simulation(c);
        if (controller != "rc" && controller != "pid" && controller != "ct")
          throw py::value_error("controller must be 'rc', 'pid' or 'ct', not '" + controller + "'");
        if (friction != "on" && friction != "off" && friction != "compensated")
          throw py::value_error("friction must be 'on', 'off' or 'compensated', not '" + friction + "'");
        cs.options.controller = controller == "pid"  ? rcgain::ControllerKind::PID
                                : controller == "ct" ? rcgain::ControllerKind::CT
                                                     : rcgain::ControllerKind::RC;
        cs.options.friction = friction == "off"           ? rcgain::FrictionMode::Off
                              : friction == "compensated" ? rcgain::FrictionMode::Compensated
                                                          : rcgain::FrictionMode::On;
        if (!integrator.empty()) {
          auto ig = rcgain::integrator_from_name(integrator);
          if (!ig) throw py::value_error("integrator must be 'rosw', 'dopri5' or 'rk4', not '" + integrator + "'");
          cs.options.integrator = *ig;
        }
        if (!rate.is_none()) cs.options.control_rate = checked_rate(rate);
        rcgain::SimulationResult r = [&] {
          py::gil_scoped_release release;
          return rcgain::simulate(cs.loop, cs.scenarios.front(), cs.options);
        }();
        py::object d = to_python(rcgain::simulation_json(r, cs.options));
        d["t"] = r.t;
        d["error"] = r.error.nested();
        d["u"] = r.u.nested();
        return d;
      },
      py::arg("case"), py::arg("controller") = "rc", py::arg("friction") = "on", py::arg("integrator") = "",
      py::arg("strict") = false, py::arg("rate") = py::none(),
      "Simulates the case's first scenario (case: a file path or a dict): metrics as rcgain simulate --json writes "
      "them, plus t, error, u samples. rate: the controller's sample rate in Hz (0: continuous; None: the case's).");
  m.def(
      "simulate_batch",
      [](const py::object& case_file, const py::object& gains, const py::object& scenarios, const py::object& rate,
         const py::object& threads_arg, const py::object& strict) {
        const int threads = as_int(threads_arg, "threads");
        rcgain::Case c = read_case(case_file, as_bool(strict, "strict"));
        rcgain::CaseSimulation cs = rcgain::case_simulation(c);
        if (!rate.is_none()) cs.options.control_rate = checked_rate(rate);
        // gain sets: dicts in the case's "gains" form, each over the case's own gains
        std::vector<std::optional<rcgain::Gains>> sets;
        if (gains.is_none()) {
          sets.push_back(std::nullopt);
        } else {
          if (!py::isinstance<py::list>(gains) && !py::isinstance<py::tuple>(gains))
            throw py::type_error("gains must be a list of dicts (each in the case's \"gains\" form)");
          std::size_t k = 0;
          for (const py::handle& g : gains) {
            if (!py::isinstance<py::dict>(g)) throw py::type_error("gains[" + std::to_string(k) + "] must be a dict");
            const std::string where = "<gains[" + std::to_string(k++) + "]>";
            nlohmann::json merged = rcgain::gains_json(c.gains);
            const nlohmann::json given = json_of(g, where);
            for (auto it = given.begin(); it != given.end(); ++it) merged[it.key()] = it.value();
            sets.push_back(rcgain::parse_gains(rcgain::Field(merged, where), c.robot.dof()));
          }
        }
        std::vector<rcgain::Scenario> chosen;
        if (scenarios.is_none()) {
          chosen = cs.scenarios;
        } else {
          if (!py::isinstance<py::list>(scenarios) && !py::isinstance<py::tuple>(scenarios))
            wrong_type("scenarios", "a list of scenario names", scenarios);
          std::size_t k = 0;
          for (const py::handle& h : scenarios) {
            const std::string name = as_str(h, "scenarios[" + std::to_string(k++) + "]");
            auto it = std::find_if(cs.scenarios.begin(), cs.scenarios.end(), [&](const auto& sc) { return sc.name == name; });
            if (it == cs.scenarios.end()) throw py::value_error("no scenario named '" + name + "' in the case");
            chosen.push_back(*it);
          }
        }
        std::vector<rcgain::BatchJob> jobs;
        for (const auto& g : sets)
          for (const auto& sc : chosen) jobs.push_back({g, sc, std::nullopt});
        rcgain::BatchOptions bo;
        bo.threads = threads;
        std::vector<rcgain::SimulationResult> runs = [&] {
          py::gil_scoped_release release;
          return rcgain::simulate_batch(cs.loop, jobs, cs.options, bo);
        }();
        py::list out;
        for (std::size_t j = 0; j < runs.size(); ++j) {
          nlohmann::json d = rcgain::simulation_json(runs[j], cs.options);
          d["scenario"] = jobs[j].scenario.name;
          d["gain_set"] = static_cast<int>(j / chosen.size());
          out.append(to_python(d));
        }
        return out;
      },
      py::arg("case"), py::arg("gains") = py::none(), py::arg("scenarios") = py::none(), py::arg("rate") = py::none(),
      py::arg("threads") = 0, py::arg("strict") = false,
      "Simulates every gain set (dicts in the case's \"gains\" form, each over the case's own; None: the case's) on "
      "every scenario named (None: all the case's) on all cores (threads = 0): a list of metric dicts as rcgain "
      "simulate --json writes them, gain-set major, each with 'gain_set' (its index) and 'scenario'.");
  m.def(
      "tune",
      [](const py::object& case_file, const py::object& solver_arg, const py::object& strict) {
        const std::string solver = as_str(solver_arg, "solver");
        if (solver != "ipopt" && solver != "nlopt") throw py::value_error("solver must be 'ipopt' or 'nlopt', not '" + solver + "'");
        rcgain::Case c = read_case(case_file, as_bool(strict, "strict"));
        rcgain::TuneOptions o;
        o.solver = solver;
        const rcgain::CertifyOptions own = rcgain::case_certify_options(c);  // the case's bounds file, if it names one
        o.given_bounds = own.given_bounds;
        o.bounds_file = own.bounds_file;
        rcgain::TuneResult r = [&] {
          py::gil_scoped_release release;
          return rcgain::tune(c, o);
        }();
        if (!r.success) {
          // the diagnosis as text (the message) and as data (the exception's attributes)
          py::object cls = py::module_::import("rcgain").attr("TuneError");
          py::object e = cls("tuning failed: " + r.message + "\n" + rcgain::failure_diagnosis(r));
          e.attr("diagnosis") = to_python(r.diagnosis.json());
          e.attr("closest_attempt") = r.have_attempt ? to_python(rcgain::gainset_json(c, r)) : py::none();
          PyErr_SetObject(cls.ptr(), e.ptr());
          throw py::error_already_set();
        }
        return to_python(rcgain::gainset_json(c, r));
      },
      py::arg("case"), py::arg("solver") = "ipopt", py::arg("strict") = false, "Tunes, certifies and verifies; returns the gain set as rcgain tune writes it. A failure raises "
      "TuneError: its message carries the diagnosis, its .diagnosis and .closest_attempt the data.");
}
