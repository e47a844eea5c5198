#include <mpi.h>

#include <climits>
#include <cstdio>

#include "apps/mpi_job.h"
#include "core/error.h"

namespace kp::app {

namespace {

class MpiJob final : public Job {
 public:
  MpiJob() {
    int provided = 0;
    MPI_Init_thread(nullptr, nullptr, MPI_THREAD_FUNNELED, &provided);  // only this thread calls MPI
    MPI_Comm_rank(MPI_COMM_WORLD, &rank_);
    MPI_Comm_size(MPI_COMM_WORLD, &size_);
    MPI_Comm local;
    MPI_Comm_split_type(MPI_COMM_WORLD, MPI_COMM_TYPE_SHARED, rank_, MPI_INFO_NULL, &local);
    MPI_Comm_rank(local, &local_rank_);
    MPI_Comm_free(&local);
  }
  int rank() const override { return rank_; }
  int size() const override { return size_; }
  int local_rank() const override { return local_rank_; }
  void allreduce_sum(std::span<float> values) override {
    KP_REQUIRE(values.size() <= static_cast<std::size_t>(INT_MAX), "allreduce of ", values.size(),
               " values: more than one MPI message holds");
    MPI_Allreduce(MPI_IN_PLACE, values.data(), static_cast<int>(values.size()), MPI_FLOAT, MPI_SUM, MPI_COMM_WORLD);
  }

 private:
  int rank_ = 0, size_ = 1, local_rank_ = 0;
};

std::unique_ptr<MpiJob> job;

}  // namespace

Job* join_job() {
  if (!job && launched_as_rank()) job = std::make_unique<MpiJob>();
  return job.get();
}

Job* current_job() { return job.get(); }

void leave_job() {
  if (!job) return;
  job.reset();
  MPI_Finalize();
}

void abort_job(const std::string& program, const std::string& message, int code) {
  std::fprintf(stderr, "%s: error on rank %d of %d: %s\n", program.c_str(), job ? job->rank() : 0,
               job ? job->size() : 1, message.c_str());
  std::fflush(stderr);
  MPI_Abort(MPI_COMM_WORLD, code);
  std::abort();  // MPI_Abort does not return
}

}  // namespace kp::app
