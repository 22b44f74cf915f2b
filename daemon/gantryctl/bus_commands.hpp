#pragma once
// gantryctl's commands that talk to a running gantryd over the CAN bus (docs/job-protocol.md):
// submit, status, start, stop, abort, reset, power, home, jog.

#include <ostream>

namespace gantry::cli {

int run_submit(int argc, char** argv, int first, std::ostream& out, std::ostream& err);
// status | start | stop | abort | reset | power: argv[first - 1] names the command.
int run_control(int argc, char** argv, int first, std::ostream& out, std::ostream& err);
// home [x|y|z|all]: sends HOME and follows it until its DONE (or FAULT).
int run_home(int argc, char** argv, int first, std::ostream& out, std::ostream& err);
// jog x|y|z VELOCITY [--for S]: JOG every 100 ms (the dead-man's refresh) until Ctrl-C, SIGTERM
// or --for, then JOG 0 and the jog's DONE.
int run_jog(int argc, char** argv, int first, std::ostream& out, std::ostream& err);

}  // namespace gantry::cli
