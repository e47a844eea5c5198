// The MPI job this process is a rank of, when mpirun or srun started it: the engine's Collective
// over MPI_COMM_WORLD. Built with MPI (CMake option KEYPOSE_MPI, on when Open MPI is found);
// without it, a process started under mpirun is told so instead of training alone N times.
#pragma once

#include <memory>
#include <string>

#include "engine/collective.h"
#include "engine/context.h"

namespace kp::app {

class Job : public Collective {
 public:
  virtual int local_rank() const = 0;  // among the ranks on this machine (picks the GPU)
};

// True when the environment says a launcher started this process as one rank of several
// (Open MPI's mpirun, PMIx or PMI as srun sets them).
bool launched_as_rank();
// The context options of a rank: `device` (--device) if given, else its GPU by local rank.
ContextOptions rank_context_options(const std::string& device, const Job* job);
// Joins the job once (MPI_Init) and returns it; null when not launched as a rank. Throws
// kp::Error in a build without MPI when launched as one.
Job* join_job();
// The job joined, if any.
Job* current_job();
// Leaves the job normally (MPI_Finalize); nothing without one.
void leave_job();
// A rank failed: prints its message with the rank and ends every rank of the job (MPI_Abort),
// so that none waits in a collective for it.
[[noreturn]] void abort_job(const std::string& program, const std::string& message, int code);

}  // namespace kp::app
