// A build without MPI (KEYPOSE_MPI off, or keypose-bench, which must run where no MPI library is
// installed): there is never a job, and a process started as a rank is told why.
#include <cstdio>
#include <cstdlib>

#include "apps/mpi_job.h"
#include "core/error.h"

namespace kp::app {

Job* join_job() {
  KP_REQUIRE(!launched_as_rank(),
             "this process was started by mpirun or srun, but this build has no MPI support: install "
             "libopenmpi-dev and rebuild (CMake option KEYPOSE_MPI), or run without mpirun to train on one device");
  return nullptr;
}

Job* current_job() { return nullptr; }

void leave_job() {}

void abort_job(const std::string& program, const std::string& message, int code) {
  std::fprintf(stderr, "%s: error: %s\n", program.c_str(), message.c_str());
  std::exit(code);
}

}  // namespace kp::app
