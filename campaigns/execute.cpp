#include "campaigns/execute.hpp"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdio>
#include <cstdlib>
#include <deque>
#include <exception>
#include <map>
#include <memory>
#include <mutex>
#include <stdexcept>
#include <thread>
#include <utility>

#ifdef UVS_HAVE_MPI
#define OMPI_SKIP_MPICXX 1  // the C API only (Open MPI's C++ bindings warn under -Wextra)
#define MPICH_SKIP_MPICXX 1
#include <mpi.h>
#endif

namespace uvs {
namespace {

Cluster g_cluster;
bool g_started = false, g_stopped = false;

long EnvLong(const char* name) {
  const char* v = std::getenv(name);
  return v ? std::strtol(v, nullptr, 10) : 0;
}

#ifdef UVS_HAVE_MPI
constexpr int kTagResult = 17;

// Texts for another rank, sent without waiting. A blocking MPI_Send, even of a 300-byte row,
// returns here only once the receiver's progress engine has taken it (Open MPI 4.1, ob1 over
// vader: ~1.2 ms each while rank 0 polls every 2 ms, spinning the sender's main thread: 0.5 s
// of a core in a 1000-run campaign on 2 ranks, 5 % of the campaign). Each text lives in the
// box until its send completed; Flush() waits for all. Main thread only (MPI_THREAD_FUNNELED).
class Outbox {
 public:
  Outbox() = default;
  Outbox(const Outbox&) = delete;
  Outbox& operator=(const Outbox&) = delete;
  ~Outbox() { Flush(); }
  void Send(std::string text, int to, int tag) {
    // std::deque keeps its elements in place as it grows and shrinks at the ends, so the
    // buffer handed to MPI_Isend stays valid until the send completes.
    pending_.emplace_back(std::move(text), MPI_REQUEST_NULL);
    auto& [t, request] = pending_.back();
    MPI_Isend(t.data(), static_cast<int>(t.size()), MPI_CHAR, to, tag, MPI_COMM_WORLD, &request);
    Reap();
  }
  /// Drops the texts of completed sends, oldest first, up to the first one still under way
  /// (only memory waits on it: Flush() completes them all).
  void Reap() {
    while (!pending_.empty()) {
      int done = 0;
      MPI_Test(&pending_.front().second, &done, MPI_STATUS_IGNORE);
      if (!done) return;
      pending_.pop_front();
    }
  }
  void Flush() {
    for (auto& p : pending_) MPI_Wait(&p.second, MPI_STATUS_IGNORE);
    pending_.clear();
  }

 private:
  std::deque<std::pair<std::string, MPI_Request>> pending_;
};
std::string ReceiveText(const MPI_Status& probed) {
  int count = 0;
  MPI_Get_count(&probed, MPI_CHAR, &count);
  std::string text(static_cast<std::size_t>(count), '\0');
  MPI_Recv(text.data(), count, MPI_CHAR, probed.MPI_SOURCE, probed.MPI_TAG, MPI_COMM_WORLD, MPI_STATUS_IGNORE);
  return text;
}

// "id\nresult": one message per finished item.
std::string Pack(long id, const std::string& result) { return std::to_string(id) + "\n" + result; }
std::pair<long, std::string> Unpack(const std::string& m) {
  const auto nl = m.find('\n');
  return {std::strtol(m.substr(0, nl).c_str(), nullptr, 10), m.substr(nl + 1)};
}

// The index of the next item of the list for whichever rank asks first: a counter on rank 0
// (a one-long RMA window, MPI_Fetch_and_op under a shared lock), so that a rank whose runs were
// cheap takes more of them. Collective to create and to destroy; Next() from the main thread
// only (MPI_THREAD_FUNNELED).
class SharedCounter {
 public:
  explicit SharedCounter(int rank) {
    MPI_Win_allocate(rank == 0 ? sizeof(long) : 0, sizeof(long), MPI_INFO_NULL, MPI_COMM_WORLD, &base_, &win_);
    if (rank == 0) {
      MPI_Win_lock(MPI_LOCK_EXCLUSIVE, 0, 0, win_);
      *base_ = 0;
      MPI_Win_unlock(0, win_);
    }
    MPI_Barrier(MPI_COMM_WORLD);
  }
  ~SharedCounter() { MPI_Win_free(&win_); }
  SharedCounter(const SharedCounter&) = delete;
  SharedCounter& operator=(const SharedCounter&) = delete;
  long Next() {
    const long one = 1;
    long got = 0;
    MPI_Win_lock(MPI_LOCK_SHARED, 0, 0, win_);
    MPI_Fetch_and_op(&one, &got, MPI_LONG, 0, 0, MPI_SUM, win_);
    MPI_Win_unlock(0, win_);
    return got;
  }

 private:
  long* base_ = nullptr;
  MPI_Win win_;
};
#endif

}  // namespace

bool MpiBuilt() {
#ifdef UVS_HAVE_MPI
  return true;
#else
  return false;
#endif
}

bool LaunchedAsRanks() {
  return EnvLong("OMPI_COMM_WORLD_SIZE") > 1 || EnvLong("PMI_SIZE") > 1 || EnvLong("PMIX_SIZE") > 1 ||
         (std::getenv("PMIX_RANK") && EnvLong("SLURM_NTASKS") > 1);
}

void StartCluster(int* argc, char*** argv) {
  if (g_started) return;
  g_started = true;
#ifdef UVS_HAVE_MPI
  if (!LaunchedAsRanks()) return;
  // Ranks all on one node (Open MPI's mpirun says so): ob1 over shared memory (vader) is a
  // complete transport there, while Open MPI's default selection first probes the high-speed
  // fabrics (pml cm's libfabric and PSM2 transports, pml ucx): 0.2 s of every start measured on
  // this project's machine, 0.38 s -> 0.17 s for MPI_Init + MPI_Finalize, a third of what 2
  // ranks added to a 6 s campaign. Only where OMPI_MCA_pml is unset: a user's choice (the
  // variable, or mpirun's --mca pml, which sets it for the ranks) stands, and across nodes
  // Open MPI chooses.
  const long size = EnvLong("OMPI_COMM_WORLD_SIZE");
  if (size > 1 && EnvLong("OMPI_COMM_WORLD_LOCAL_SIZE") == size) setenv("OMPI_MCA_pml", "ob1", /*overwrite=*/0);
  int provided = 0;
  MPI_Init_thread(argc, argv, MPI_THREAD_FUNNELED, &provided);  // only the calling thread talks MPI
  MPI_Comm_rank(MPI_COMM_WORLD, &g_cluster.rank);
  MPI_Comm_size(MPI_COMM_WORLD, &g_cluster.size);
  g_cluster.mpi = true;
#endif
}

void StopCluster() {
  if (g_stopped || !g_cluster.mpi) return;
  g_stopped = true;
#ifdef UVS_HAVE_MPI
  MPI_Finalize();
#endif
}

const Cluster& ThisCluster() { return g_cluster; }

std::string BroadcastText(const std::string& text) {
#ifdef UVS_HAVE_MPI
  if (g_cluster.mpi && g_cluster.size > 1) {
    long n = static_cast<long>(text.size());
    MPI_Bcast(&n, 1, MPI_LONG, 0, MPI_COMM_WORLD);
    std::string out = g_cluster.rank == 0 ? text : std::string(static_cast<std::size_t>(n), '\0');
    MPI_Bcast(out.data(), static_cast<int>(n), MPI_CHAR, 0, MPI_COMM_WORLD);
    return out;
  }
#endif
  return text;
}

void OnRankZero(const std::function<void()>& f) {
  std::exception_ptr error;
  std::string message;
  if (g_cluster.rank == 0) {
    try {
      f();
    } catch (const std::exception& e) {
      error = std::current_exception();
      message = e.what();
      if (message.empty()) message = "failed";
    }
  }
  message = BroadcastText(message);
  if (error) std::rethrow_exception(error);
  if (!message.empty()) throw std::runtime_error("rank 0: " + message);
}

int ResolveThreads(int threads) {
  if (threads > 0) return threads;
  const int cores = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  long local = EnvLong("OMPI_COMM_WORLD_LOCAL_SIZE");
  if (local <= 0) local = EnvLong("SLURM_NTASKS_PER_NODE");
  if (local <= 0 && g_cluster.size > 1) local = g_cluster.size;
  return std::max(1, cores / static_cast<int>(std::max(1L, local)));
}

void Execute(const std::vector<long>& items, int threads, const std::function<std::string(long)>& work,
             const std::function<void(long, const std::string&)>& done) {
  const Cluster& c = g_cluster;
  const int nt = std::max(1, std::min<int>(std::max(1, threads), static_cast<int>(std::max<std::size_t>(1, items.size()))));
  // This rank's items waiting for a worker. One process: all of them at once. Several ranks:
  // taken one at a time from the shared counter by this (main) thread, so that each worker
  // finds one waiting, and no rank idles while items are left anywhere.
  std::deque<long> queue;
  bool exhausted = true;
  std::size_t taken = items.size();
#ifdef UVS_HAVE_MPI
  std::unique_ptr<SharedCounter> counter;
  Outbox outbox;  // the results of a rank other than 0, on their way to rank 0
  if (c.size > 1) {
    counter = std::make_unique<SharedCounter>(c.rank);
    exhausted = false;
    taken = 0;
  }
#endif
  if (exhausted) queue.assign(items.begin(), items.end());

  std::mutex mu;
  std::condition_variable results_cv, queue_cv;
  std::deque<std::pair<long, std::string>> ready;
  std::atomic<bool> stop{false};
  std::exception_ptr error;
  auto worker = [&] {
    for (;;) {
      long id;
      {
        std::unique_lock<std::mutex> lock(mu);
        queue_cv.wait(lock, [&] { return stop || !queue.empty() || exhausted; });
        if (stop || queue.empty()) return;  // stopped, or nothing left anywhere
        id = queue.front();
        queue.pop_front();
      }
      results_cv.notify_one();  // the main thread may take the next item now
      try {
        std::string r = work(id);
        std::lock_guard<std::mutex> lock(mu);
        ready.emplace_back(id, std::move(r));
      } catch (...) {
        std::lock_guard<std::mutex> lock(mu);
        if (!error) error = std::current_exception();
        stop = true;
      }
      results_cv.notify_one();
      queue_cv.notify_all();
    }
  };
  std::vector<std::thread> pool;
  for (int t = 0; t < nt && !items.empty(); ++t) pool.emplace_back(worker);

  // This thread: takes items (several ranks), hands results on (rank 0: to `done`; others: to
  // rank 0). Rank 0 is done when every item's result arrived, the others when the counter ran
  // out and each of their items was sent.
  std::size_t handled = 0;
  auto finished = [&] { return c.rank == 0 ? handled >= items.size() : exhausted && handled >= taken; };
  try {
    while (!finished()) {
#ifdef UVS_HAVE_MPI
      if (counter) {
        bool take = false;
        {
          std::lock_guard<std::mutex> lock(mu);
          take = !exhausted && !stop && queue.empty();
        }
        if (take) {
          const long k = counter->Next();
          std::lock_guard<std::mutex> lock(mu);
          if (k >= static_cast<long>(items.size())) {
            exhausted = true;
          } else {
            queue.push_back(items[static_cast<std::size_t>(k)]);
            ++taken;
          }
        }
        queue_cv.notify_all();
      }
#endif
      std::deque<std::pair<long, std::string>> batch;
      {
        std::unique_lock<std::mutex> lock(mu);
        results_cv.wait_for(lock, std::chrono::milliseconds(c.size > 1 ? 2 : 200),
                            [&] { return !ready.empty() || stop || (!exhausted && queue.empty()); });
        if (error) break;
        batch.swap(ready);
      }
      for (auto& [id, r] : batch) {
        ++handled;
        if (c.rank == 0) done(id, r);
#ifdef UVS_HAVE_MPI
        else outbox.Send(Pack(id, r), 0, kTagResult);
#endif
      }
#ifdef UVS_HAVE_MPI
      if (c.rank == 0 && c.size > 1) {
        for (;;) {
          int flag = 0;
          MPI_Status st;
          MPI_Iprobe(MPI_ANY_SOURCE, kTagResult, MPI_COMM_WORLD, &flag, &st);
          if (!flag) break;
          const auto [id, r] = Unpack(ReceiveText(st));
          ++handled;
          done(id, r);
        }
      }
#endif
    }
  } catch (...) {
    std::lock_guard<std::mutex> lock(mu);
    if (!error) error = std::current_exception();
    stop = true;
  }
  {
    std::lock_guard<std::mutex> lock(mu);
    if (error) stop = true;
    exhausted = true;  // release idle workers
  }
  queue_cv.notify_all();
  for (std::thread& t : pool) t.join();
  if (error) {
#ifdef UVS_HAVE_MPI
    if (c.size > 1) {
      try {
        std::rethrow_exception(error);
      } catch (const std::exception& e) {
        std::fprintf(stderr, "uvs: error on rank %d: %s\n", c.rank, e.what());
      }
      MPI_Abort(MPI_COMM_WORLD, 3);
    }
#endif
    std::rethrow_exception(error);
  }
}

std::vector<std::string> ExecuteAll(const std::vector<long>& items, int threads,
                                    const std::function<std::string(long)>& work) {
  std::map<long, std::string> got;
  Execute(items, threads, work, [&](long id, const std::string& r) { got[id] = r; });
  std::string packed;
  if (g_cluster.rank == 0)
    for (long id : items) {
      const std::string& r = got.at(id);
      packed += std::to_string(r.size()) + ":" + r;
    }
  packed = BroadcastText(packed);
  std::vector<std::string> out;
  std::size_t pos = 0;
  while (pos < packed.size()) {
    const std::size_t colon = packed.find(':', pos);
    const std::size_t n = std::stoul(packed.substr(pos, colon - pos));
    out.push_back(packed.substr(colon + 1, n));
    pos = colon + 1 + n;
  }
  if (out.size() != items.size()) throw std::logic_error("ExecuteAll: results lost");
  return out;
}

}  // namespace uvs
