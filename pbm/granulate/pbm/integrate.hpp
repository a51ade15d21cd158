#pragma once
// The CVODE driver shared by every population balance model. A Model provides
//   std::size_t state_size(), std::size_t extra_size(), double solid_volume(q), double liquid_volume(q),
//   std::size_t solid_class(q), std::size_t compartment_of(q), const Grid& grid(), std::size_t compartments(),
//   double extra_initial(e), double extra_scale(e, v_ref),
//   void model_rhs(const double* N, double* dNdt, const double* extras, double* extra_rates)
// where extras are further integrated quantities (volume leaving the grid, liquid overflow, porosity).
// The state is scaled by the initial number and each extra by its own scale, so that absolute tolerances
// mean the same for every run.
//
// At every trigger the optional hook runs with the time and the numbers reached, and may return a
// KernelUpdate (new kernels from a fresh DEM window, a new exchange matrix, spray rates): integrate_model
// applies it to the model (which must then be passed non-const) and re-initialises the integrator from the
// same state, so the moments are continuous across the change.
//
// After every output time the optional output hook runs with the solution so far and the solver statistics
// up to now (the writer appends and flushes there); returning false stops the run there (an interrupt), and
// integrate_model returns what it has.
#include <algorithm>
#include <cmath>
#include <functional>
#include <initializer_list>
#include <optional>
#include <type_traits>
#include <string>
#include <vector>

#include <Eigen/Dense>

#include "granulate/pbm/cvode.hpp"
#include "granulate/pbm/model.hpp"

namespace granulate::pbm {

inline void accumulate(CvodeStats& a, const CvodeStats& b) {
  a.steps += b.steps;
  a.rhs_evals += b.rhs_evals;
  a.jac_evals += b.jac_evals;
  a.lin_iters += b.lin_iters;
  a.err_test_fails += b.err_test_fails;
  a.nonlin_fails += b.nonlin_fails;
  a.roots_found += b.roots_found;
}

/// Thrown inside the right-hand side when SolverOptions::should_stop says so: CVODE returns at once (an
/// unrecoverable RHS failure, never retried) and integrate_model returns the outputs reached, marked
/// interrupted.
struct StopRequested {};

/// Called at every trigger with the time, the numbers reached and which trigger fired (trigger_name).
using TriggerHook = std::function<std::optional<KernelUpdate>(double t, const std::vector<double>& N, const std::string& why)>;

/// The name of the trigger CVODE found a root of (its root info, in the order of the root functions
/// below); with several at once the process event first, then the order of the list.
inline std::string trigger_name(const std::vector<int>& root_info) {
  static const char* names[] = {"mean size", "class number", "liquid content", "interval", "process event", "d50", "compartment population"};
  if (root_info.size() > 4 && root_info[4] != 0) return names[4];
  for (std::size_t k = 0; k < root_info.size() && k < 7; ++k)
    if (root_info[k] != 0) return names[k];
  return "trigger";
}
using OutputHook = std::function<bool(const Solution& so_far, const CvodeStats& stats_so_far)>;

template <class Model>
Solution integrate_model(Model& c, const std::vector<double>& N0, const OutputTimes& times, const SolverOptions& opt,
                         const Triggers& trig, const TriggerHook& on_trigger = {}, const OutputHook& on_output = {}) {
  const std::size_t ns = c.state_size(), ne = c.extra_size();
  if (N0.size() != ns) throw CvodeError("initial state: " + std::to_string(ns) + " values expected, got " + std::to_string(N0.size()));
  double Nref = 0, Vref = 0;
  for (std::size_t q = 0; q < ns; ++q) {
    if (!(N0[q] >= 0)) throw CvodeError("initial state: negative or non-finite number in state " + std::to_string(q));
    Nref += N0[q];
    Vref += N0[q] * c.solid_volume(q);
  }
  if (!(Nref > 0)) throw CvodeError("initial distribution is empty");
  const RestartState* rs = opt.resume;
  if (rs) {
    if (rs->y.size() != ns + ne) throw CvodeError("restart state: " + std::to_string(ns + ne) + " values expected, got " + std::to_string(rs->y.size()));
    Nref = rs->Nref;
    Vref = rs->Vref;
  }
  std::vector<double> Nw(ns), dn(ns), ex(ne), exv(ne), escale(ne);
  for (std::size_t e = 0; e < ne; ++e) escale[e] = c.extra_scale(e, Vref);
  auto f = [&](double, const double* y, double* yd) {
    if (opt.should_stop && opt.should_stop()) throw StopRequested{};
    for (std::size_t q = 0; q < ns; ++q) Nw[q] = y[q] * Nref;
    for (std::size_t e = 0; e < ne; ++e) exv[e] = y[ns + e] * escale[e];
    c.model_rhs(Nw.data(), dn.data(), exv.data(), ex.data());
    for (std::size_t q = 0; q < ns; ++q) yd[q] = dn[q] / Nref;
    for (std::size_t e = 0; e < ne; ++e) yd[ns + e] = ex[e] / escale[e];
  };
  const std::size_t nt = ns + ne;
  const LinearSolver ls = opt.linear ? *opt.linear : (nt <= 200 ? LinearSolver::Dense : LinearSolver::Spgmr);
  Cvode cv(nt, f, ls);
  std::vector<double> y(nt, 0.0);
  for (std::size_t q = 0; q < ns; ++q) y[q] = N0[q] / Nref;
  for (std::size_t e = 0; e < ne; ++e) y[ns + e] = c.extra_initial(e) / escale[e];
  const double t0 = rs ? rs->t : times.empty() ? 0.0 : std::min(0.0, times[0]);
  if (rs) y = rs->y;
  cv.init(t0, y);
  // Absolute tolerances: a number state is controlled in number (atol of the reference number) and, for
  // classes larger than the mean volume, in the volume it carries (atol of the reference volume). The
  // volume balance is a linear invariant of the right-hand side, and BDF/Newton keeps it except where
  // CVODE corrects a small violation of the non-negativity constraint (it moves the correction by up to the
  // tolerance). With a number tolerance alone, that correction in a class of volume x adds up to atol x of
  // volume: after gelation (product kernel) or at long times the lost-volume total then depended on the
  // tolerances (-2.7 % dense, +5035 % SPGMR). With the volume scaling the balance stays within 10 rtol.
  std::vector<double> atol(nt, opt.atol_scale);
  const double vmean = Vref / Nref;
  for (std::size_t q = 0; q < ns; ++q)
    if (c.solid_volume(q) > vmean) atol[q] = opt.atol_scale * vmean / c.solid_volume(q);
  cv.tolerances(opt.rtol, atol);
  cv.nonnegative();
  cv.set_max_steps(opt.max_steps);
  // Compartment-block Jacobi preconditioner for the iterative solver, where the model provides the blocks.
  std::vector<Eigen::PartialPivLU<Eigen::MatrixXd>> lus;
  std::vector<Eigen::MatrixXd> jac;
  if constexpr (requires(std::size_t b, const double* N, double* J) { c.jacobian_block(b, N, J); c.block_size(); }) {
    const std::size_t bs = c.block_size(), nb = ns / bs;
    // Where it helps: with several compartments the blocks are much smaller than the system. With one
    // compartment the "block" is the whole dense Jacobian and its factorisation costs more than it saves
    // (measured: 1.56 s against 0.21 s without, 10 x 40 classes).
    const bool use = opt.preconditioner ? *opt.preconditioner : nb >= 2;
    if (ls == LinearSolver::Spgmr && use) {
      lus.resize(nb);
      jac.assign(nb, Eigen::MatrixXd());
      cv.set_preconditioner(
          [&, bs, nb](double, const double* yy, double gamma, bool jok) {
            if (opt.should_stop && opt.should_stop()) throw StopRequested{};
            if (!jok || jac[0].size() == 0) {
              std::vector<double> Nn(ns);
              for (std::size_t q = 0; q < ns; ++q) Nn[q] = yy[q] * Nref;
              Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> J(bs, bs);
              for (std::size_t b = 0; b < nb; ++b) {
                c.jacobian_block(b, Nn.data(), J.data());  // d f / d N = d f_scaled / d y (same scaling)
                jac[b] = J;
              }
            }
            for (std::size_t b = 0; b < nb; ++b)
              lus[b].compute(Eigen::MatrixXd::Identity(Eigen::Index(bs), Eigen::Index(bs)) - gamma * jac[b]);
          },
          [&, bs, nb](const double* r, double* z) {
            for (std::size_t b = 0; b < nb; ++b) {
              Eigen::Map<const Eigen::VectorXd> rb(r + b * bs, Eigen::Index(bs));
              Eigen::Map<Eigen::VectorXd> zb(z + b * bs, Eigen::Index(bs));
              zb = lus[b].solve(rb);
            }
            for (std::size_t q = ns; q < nt; ++q) z[q] = r[q];  // extras: identity
          });
    }
  }
  // Triggers: root functions of the scaled state against a reference state, re-armed at each firing.
  std::vector<double> yref = y;
  auto mean_size = [&](const double* s) {
    double m0 = 0, m1 = 0;
    for (std::size_t q = 0; q < ns; ++q) {
      m0 += s[q];
      m1 += s[q] * c.solid_volume(q);
    }
    return m0 > 0 ? m1 / m0 : 0.0;
  };
  double ref_mean = 0, ref_total = 0;
  // Liquid and solid volume per compartment (the liquid trigger is the largest relative change among them).
  const std::size_t nct = c.compartments();
  std::vector<double> liq(nct), solid_c(nct), ref_liq(nct);
  auto liquid = [&](const double* s, std::vector<double>& l, std::vector<double>* v) {
    std::fill(l.begin(), l.end(), 0.0);
    if (v) std::fill(v->begin(), v->end(), 0.0);
    for (std::size_t q = 0; q < ns; ++q) {
      l[c.compartment_of(q)] += s[q] * c.liquid_volume(q);
      if (v) (*v)[c.compartment_of(q)] += s[q] * c.solid_volume(q);
    }
  };
  double ref_time = t0;
  // The bed's d50 (the solid marginal over all compartments) and the compartments' populations.
  const Grid& grid = c.grid();
  std::vector<double> marginal(grid.size()), pop(nct), ref_pop(nct);
  auto d50 = [&](const double* s) {
    std::fill(marginal.begin(), marginal.end(), 0.0);
    for (std::size_t q = 0; q < ns; ++q) marginal[c.solid_class(q)] += s[q];
    return percentile_diameter(grid, marginal.data(), 0.5);
  };
  auto populations = [&](const double* s, std::vector<double>& out) {
    std::fill(out.begin(), out.end(), 0.0);
    for (std::size_t q = 0; q < ns; ++q) out[c.compartment_of(q)] += s[q];
  };
  double ref_d50 = 0;
  // Process events: the next one after the present time (events at or before the start are the initial state).
  std::size_t next_event = 0;
  auto pass_events = [&](double now) {
    while (next_event < trig.events.size() && trig.events[next_event] <= now + 1e-12 * std::max(1.0, std::fabs(now))) ++next_event;
  };
  pass_events(t0);
  auto rearm = [&] {
    if (trig.liquid_content_change > 0) liquid(yref.data(), ref_liq, nullptr);
    ref_mean = mean_size(yref.data());
    ref_total = 0;
    for (std::size_t q = 0; q < ns; ++q) ref_total += yref[q];
    if (trig.d50_change > 0) ref_d50 = d50(yref.data());
    if (trig.population_change > 0) populations(yref.data(), ref_pop);
  };
  rearm();
  if (trig.active()) {
    cv.set_roots(7, [&](double tt, const double* s, double* g) {
      g[3] = trig.interval > 0 ? (tt - ref_time) - trig.interval : -1.0;
      g[4] = next_event < trig.events.size() ? tt - trig.events[next_event] : -1.0;
      // Liquid, per compartment: relative to the compartment's reference content, or (from dry) to its solid
      // volume now, as a liquid/solid ratio; the largest change over the compartments.
      double lmove = -1;
      if (trig.liquid_content_change > 0) {
        liquid(s, liq, &solid_c);
        for (std::size_t k = 0; k < nct; ++k) {
          const double lref = ref_liq[k] > 0 ? ref_liq[k] : solid_c[k];
          if (lref > 0) lmove = std::max(lmove, std::fabs(liq[k] - ref_liq[k]) / lref);
        }
      }
      g[2] = trig.liquid_content_change > 0 && lmove >= 0 ? lmove - trig.liquid_content_change : -1.0;
      g[0] = trig.mean_size_change > 0 ? std::fabs(mean_size(s) / ref_mean - 1) - trig.mean_size_change : -1.0;
      double worst = 0;
      if (trig.class_number_change > 0)
        for (std::size_t q = 0; q < ns; ++q) worst = std::max(worst, std::fabs(s[q] - yref[q]) / (yref[q] + 1e-6 * ref_total));
      g[1] = trig.class_number_change > 0 ? worst - trig.class_number_change : -1.0;
      g[5] = trig.d50_change > 0 && ref_d50 > 0 ? std::fabs(d50(s) / ref_d50 - 1) - trig.d50_change : -1.0;
      double moved = 0;
      if (trig.population_change > 0) {
        populations(s, pop);
        for (std::size_t k = 0; k < nct; ++k) moved = std::max(moved, std::fabs(pop[k] - ref_pop[k]) / (ref_pop[k] > 0 ? ref_pop[k] : ref_total));
      }
      g[6] = trig.population_change > 0 && ref_total > 0 ? moved - trig.population_change : -1.0;
    });
  }
  Solution sol;
  double t = t0;
  auto restart_point = [&](std::size_t it) {
    if (!opt.on_restart) return;
    RestartState r;
    r.t = t;
    r.y = y;
    r.Nref = Nref;
    r.Vref = Vref;
    r.output_index = it;
    r.outputs_done = sol.first + sol.times.size();
    r.trigger_times = sol.trigger_times;
    r.trigger_reasons = sol.trigger_reasons;
    const CvodeStats& st = sol.stats;
    const long v[7] = {st.steps, st.rhs_evals, st.jac_evals, st.lin_iters, st.err_test_fails, st.nonlin_fails, st.roots_found};
    std::copy(v, v + 7, r.stats);
    opt.on_restart(r);
  };
  std::size_t it0 = 0;
  if (rs) {
    it0 = rs->output_index;
    sol.first = rs->outputs_done;
    sol.trigger_times = rs->trigger_times;
    sol.trigger_reasons = rs->trigger_reasons;
    CvodeStats& st = sol.stats;
    st.steps = rs->stats[0]; st.rhs_evals = rs->stats[1]; st.jac_evals = rs->stats[2]; st.lin_iters = rs->stats[3];
    st.err_test_fails = rs->stats[4]; st.nonlin_fails = rs->stats[5]; st.roots_found = rs->stats[6];
  } else {
    restart_point(0);
  }
  try {
  for (std::size_t it = it0; it < times.size(); ++it) {
    const double tout = times[it];
    while (tout > t) {
      t = cv.advance(tout, y);
      if (cv.root_found()) {
        sol.trigger_times.push_back(t);
        sol.trigger_reasons.push_back(trigger_name(cv.root_info()));
        // The state at a root is interpolated and may hold round-off negatives (|y| ~ atol); the restart
        // must satisfy the constraints, so those are set to zero. Anything larger is an error.
        for (std::size_t q = 0; q < nt; ++q) {
          if (y[q] < -100 * opt.atol_scale)
            throw CvodeError("state component " + std::to_string(q) + " = " + std::to_string(y[q]) + " (scaled) < 0 at t = " + std::to_string(t));
          if (y[q] < 0) y[q] = 0;
        }
        accumulate(sol.stats, cv.stats());  // CVodeReInit restarts the counters
        if (on_trigger) {
          std::vector<double> Nt(ns);
          for (std::size_t q = 0; q < ns; ++q) Nt[q] = y[q] * Nref;
          if (const std::optional<KernelUpdate> upd = on_trigger(t, Nt, sol.trigger_reasons.back()); upd && !upd->empty()) {
            if constexpr (std::is_const_v<Model>) throw std::invalid_argument("a kernel update needs a non-const model");
            else c.apply(*upd);
          }
        }
        yref = y;  // re-arm the triggers at this state and restart cleanly (with the new kernels, if any)
        ref_time = t;
        pass_events(t);
        rearm();
        restart_point(it);
        cv.init(t, y);
      }
    }
    if (!opt.keep_history && !sol.times.empty()) {  // only the latest output is kept (the writer has the rest)
      sol.first += sol.times.size();
      sol.times.clear();
      sol.N.clear();
      sol.extras.clear();
    }
    sol.times.push_back(tout);
    std::vector<double> N(ns);
    for (std::size_t q = 0; q < ns; ++q) N[q] = y[q] * Nref;
    sol.N.push_back(std::move(N));
    std::vector<double> e(ne);
    for (std::size_t k = 0; k < ne; ++k) e[k] = y[ns + k] * escale[k];
    sol.extras.push_back(std::move(e));
    if (on_output) {
      CvodeStats now = sol.stats;
      accumulate(now, cv.stats());
      if (!on_output(sol, now)) break;
    }
  }
  } catch (const StopRequested&) {
    accumulate(sol.stats, cv.stats());
    sol.interrupted = true;  // stopped inside a CVODE call: the outputs reached are kept
    return sol;
  } catch (const CvodeError& err) {
    accumulate(sol.stats, cv.stats());
    throw IntegrationFailure(err.what(), std::move(sol));  // keep every output reached
  }
  accumulate(sol.stats, cv.stats());
  return sol;
}

}  // namespace granulate::pbm
