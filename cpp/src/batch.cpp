#include "flexarm/batch.hpp"

#include <condition_variable>
#include <exception>
#include <memory>
#include <mutex>
#include <thread>

#include "flexarm/validation.hpp"
#include "flexarm/workspace.hpp"

namespace flexarm {

int batch_threads(int requested, std::size_t cases) {
  if (requested < 0)
    invalid("threads", std::to_string(requested), "a whole number >= 1, or 0 for one thread per hardware thread");
  int n = requested;
  if (n == 0) n = static_cast<int>(std::thread::hardware_concurrency());
  if (n < 1) n = 1;  // hardware_concurrency() may return 0 when unknown
  const std::size_t most = cases > 0 ? cases : 1;
  if (static_cast<std::size_t>(n) > most) n = static_cast<int>(most);
  return n;
}

std::vector<std::string> run_cases(std::size_t count, const CaseJob& job, const BatchOptions& options) {
  std::vector<std::string> errors(count);
  if (count == 0) return errors;
  const int workers = batch_threads(options.threads, count);

  std::atomic<std::size_t> next{0};
  std::atomic<bool> cancelled{false};
  std::mutex mutex;
  std::condition_variable finished;
  int running = workers;

  // Each worker writes only errors[k] of the cases it took: no two threads
  // touch the same element.
  auto work = [&](int worker) {
    for (;;) {
      if (cancelled.load(std::memory_order_relaxed)) break;
      const std::size_t k = next.fetch_add(1, std::memory_order_relaxed);
      if (k >= count) break;
      try {
        job(k, worker, cancelled);
      } catch (const BatchCancelled& e) {
        errors[k] = e.what();
      } catch (const std::exception& e) {
        errors[k] = e.what();
        if (errors[k].empty()) errors[k] = "error (exception without a message)";
      } catch (...) {
        errors[k] = "error (an exception that is not a std::exception)";
      }
    }
    {
      std::lock_guard<std::mutex> lock(mutex);
      --running;
    }
    finished.notify_all();
  };

  std::vector<std::thread> pool;
  pool.reserve(static_cast<std::size_t>(workers));
  try {
    for (int w = 0; w < workers; ++w) pool.emplace_back(work, w);
  } catch (...) {  // could not start a thread: stop the ones that run
    cancelled = true;
    {
      std::lock_guard<std::mutex> lock(mutex);
      running -= workers - static_cast<int>(pool.size());
    }
    for (auto& t : pool) t.join();
    throw;
  }

  std::exception_ptr poll_error;
  {
    std::unique_lock<std::mutex> lock(mutex);
    while (running > 0) {
      if (options.poll && !poll_error) {
        if (finished.wait_for(lock, options.poll_period, [&] { return running == 0; })) break;
        lock.unlock();
        try {
          options.poll();
        } catch (...) {
          poll_error = std::current_exception();
          cancelled = true;
        }
        lock.lock();
      } else {
        finished.wait(lock, [&] { return running == 0; });
      }
    }
  }
  for (auto& t : pool) t.join();
  if (poll_error) std::rethrow_exception(poll_error);
  return errors;
}

std::vector<BatchResult> simulate_batch(const std::vector<BatchCase>& cases, const BatchOptions& options) {
  for (std::size_t k = 0; k < cases.size(); ++k) {
    const std::string name = "cases[" + std::to_string(k) + "]";
    if (cases[k].arm == nullptr) invalid(name + ".arm", "a null pointer", "an Arm");
    if (cases[k].torques.is_function())
      invalid(name + ".torques", "a function",
              "per-joint torque inputs (profiles, JointPD, tables): a function cannot run in a batch");
  }
  std::vector<BatchResult> results(cases.size());
  const int workers = batch_threads(options.threads, cases.size());

  // One workspace per worker, rebuilt when the worker moves to another arm
  // (a simulation is far more work than building one).
  struct Slot {
    const Arm* arm = nullptr;
    std::unique_ptr<Workspace> ws;
  };
  std::vector<Slot> slots(static_cast<std::size_t>(workers));

  auto job = [&](std::size_t k, int worker, const std::atomic<bool>& cancelled) {
    const BatchCase& c = cases[k];
    Slot& slot = slots[static_cast<std::size_t>(worker)];
    if (slot.arm != c.arm) {
      slot.ws = std::make_unique<Workspace>(*c.arm);
      slot.arm = c.arm;
    }
    SimulationOptions o = c.options;
    if (workers > 1 && o.threads == 0) o.threads = 1;  // the batch's workers use the cores already
    o.poll = [&cancelled, own = c.options.poll] {
      if (cancelled.load(std::memory_order_relaxed)) throw BatchCancelled();
      if (own) own();
    };
    results[k].trajectory = simulate(*c.arm, *slot.ws, c.torques, o);
  };
  const std::vector<std::string> errors = run_cases(cases.size(), job, options);
  for (std::size_t k = 0; k < cases.size(); ++k) results[k].error = errors[k];
  return results;
}

}  // namespace flexarm
