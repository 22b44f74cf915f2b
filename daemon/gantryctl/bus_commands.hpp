#pragma once
// gantryctl's commands that talk to a running gantryd over the CAN bus (docs/job-protocol.md):
// submit, status, start, stop, abort, reset, power, home, jog; and the jog by distance that
// gantryctl identify --excite makes.

#include <ostream>
#include <string>

namespace gantry::cli {

int run_submit(int argc, char** argv, int first, std::ostream& out, std::ostream& err);
// status | start | stop | abort | reset | power: argv[first - 1] names the command.
int run_control(int argc, char** argv, int first, std::ostream& out, std::ostream& err);
// home [x|y|z|all]: sends HOME and follows it until its DONE (or FAULT).
int run_home(int argc, char** argv, int first, std::ostream& out, std::ostream& err);
// jog x|y|z VELOCITY [--for S]: JOG every 100 ms (the dead-man's refresh) until Ctrl-C, SIGTERM
// or --for, then JOG 0 and the jog's DONE.
int run_jog(int argc, char** argv, int first, std::ostream& out, std::ostream& err);

// Why a jog by distance of `distance_mm` at up to `velocity_mm_s` does not fit JOG_DISTANCE's
// fields, or empty when it does; `velocity_what` names the velocity in the caller's words.
std::string jog_distance_problem(double distance_mm, double velocity_mm_s,
                                 const char* velocity_what);

// One jog by distance of axis `axis` (named `label` in the messages) through gantryd's control
// socket at `socket`, as gantryctl jog --distance sends and follows it: its lines on `out`, a
// refusal in the daemon's words on `err` ("gantryctl <who>: ..."). The exit code: 0 when the
// axis reached the target; `timeout_s` bounds each wait for an answer.
int jog_by_distance(const std::string& socket, double timeout_s, int axis, const std::string& label,
                    double distance_mm, double velocity_mm_s, const char* who, std::ostream& out,
                    std::ostream& err);

}  // namespace gantry::cli
