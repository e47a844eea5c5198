#include <cstdlib>

#include "apps/mpi_job.h"

namespace kp::app {

bool launched_as_rank() {
  for (const char* v : {"OMPI_COMM_WORLD_SIZE", "PMIX_RANK", "PMI_RANK", "PMI_SIZE"})
    if (const char* s = std::getenv(v); s && *s) return true;
  return false;
}

}  // namespace kp::app
