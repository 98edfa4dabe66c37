// The extension module lwit._lwit: the agent class and the fixed sizes. lwit/__init__.py is
// the public face (StepResult and the documented signatures).
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include "lwit/sizes.h"
#include "py_agent.h"

namespace py = pybind11;

PYBIND11_MODULE(_lwit, m) {
  m.doc() = "lwit's C++ agent (use the lwit package, not this module)";
  m.attr("H") = lwit::kH;
  m.attr("W") = lwit::kW;
  m.attr("K") = lwit::kK;
  m.attr("N") = lwit::kN;
  m.attr("F") = lwit::kF;
  m.attr("C") = lwit::kC;
  m.attr("NA") = lwit::kNA;
  m.attr("ACTIONS") = lwit::kActions;
  m.attr("NO") = lwit::kNO;
  m.attr("L_MAX") = lwit::kLMax;

  py::class_<lwit_py::PyAgent>(m, "Agent")
      .def(py::init<const std::string&, int>(), py::arg("model_path"), py::arg("threads") = 2)
      .def("begin_episode", &lwit_py::PyAgent::begin_episode, py::arg("goal"), py::arg("instructions"))
      .def("step", &lwit_py::PyAgent::step, py::arg("frames"), py::arg("format") = "RGB8")
      .def("step_detections", &lwit_py::PyAgent::step_detections, py::arg("views"),
           py::arg("center_masks") = py::none())
      .def("close", &lwit_py::PyAgent::close)
      .def_property_readonly("closed", &lwit_py::PyAgent::closed)
      .def_property_readonly("threads", &lwit_py::PyAgent::threads)
      .def_property_readonly("has_detector", &lwit_py::PyAgent::has_detector)
      .def_property_readonly("model_path", &lwit_py::PyAgent::model_path)
      .def_property_readonly("action_names", &lwit_py::PyAgent::action_names)
      .def_property_readonly("class_names", &lwit_py::PyAgent::class_names);
}
