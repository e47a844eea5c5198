// What the mpirun-started and the plain process share, with or without MPI built in: whether this
// process was launched as a rank, and the device a rank takes.
#include <cstdlib>

#include "apps/mpi_job.h"

namespace kp::app {

bool launched_as_rank() {
  for (const char* v : {"OMPI_COMM_WORLD_SIZE", "PMIX_RANK", "PMI_RANK", "PMI_SIZE"})
    if (const char* s = std::getenv(v); s && *s) return true;
  return false;
}

ContextOptions rank_context_options(const std::string& device, const Job* job) {
  ContextOptions o;
  o.device = device;
  o.local_rank = job ? job->local_rank() : 0;
  return o;
}

}  // namespace kp::app
