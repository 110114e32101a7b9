// The one error type of the processor-in-the-loop parts: a failed run, with its exit status.
#pragma once

#include <stdexcept>
#include <string>

namespace fsmc::pil {

/// A failure of the run: one sentence (what()) and the exit status the program returns (1, or 130
/// when interrupted). Reported by the caller after the child process has been stopped.
struct PilError : std::runtime_error {
    explicit PilError(const std::string& m, int c = 1) : std::runtime_error(m), code(c) {}
    int code;
};

/// Throws PilError("interrupted", 130) once SIGINT/SIGTERM set fsmc::sim::gStopRequested.
void checkStop();

}  // namespace fsmc::pil
