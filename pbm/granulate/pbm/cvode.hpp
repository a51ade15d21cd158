#pragma once
// Small RAII wrapper around SUNDIALS CVODE (BDF + Newton). Every SUNDIALS call's return code is checked;
// a failure throws CvodeError with the function's name, the code and the time reached.
#include <functional>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

namespace granulate::pbm {

class CvodeError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

struct CvodeStats {
  long steps = 0, rhs_evals = 0, jac_evals = 0, lin_iters = 0, err_test_fails = 0, nonlin_fails = 0, roots_found = 0;
};

/// The name of a CVODE return code ("CV_TOO_MUCH_WORK", "CV_CONSTR_FAIL", ...).
std::string cvode_flag_name(int flag);

enum class LinearSolver { Dense, Spgmr };

class Cvode {
 public:
  /// f(t, y, ydot): writes dy/dt. Exceptions thrown by f become a CVODE RHS failure and are re-thrown.
  using Rhs = std::function<void(double, const double*, double*)>;
  /// g(t, y, gout): root functions (CVodeRootInit), nroot values.
  using Roots = std::function<void(double, const double*, double*)>;

  Cvode(std::size_t n, Rhs f, LinearSolver ls);
  ~Cvode();
  Cvode(const Cvode&) = delete;
  Cvode& operator=(const Cvode&) = delete;

  /// (Re)initialises at t0 with state y0 (also after a kernel change: a clean restart).
  void init(double t0, const std::vector<double>& y0);
  void tolerances(double rtol, const std::vector<double>& atol);
  void nonnegative();  // CVodeSetConstraints: every component >= 0
  void set_max_steps(long n);
  void set_roots(int nroot, Roots g);
  /// Left preconditioner for SPGMR: setup(t, y, gamma, jacobian_ok) prepares P ~ I - gamma J (reusing the
  /// stored J when jacobian_ok), solve(r, z) gives z = P^-1 r.
  using PrecSetup = std::function<void(double, const double*, double, bool)>;
  using PrecSolve = std::function<void(const double*, double*)>;
  void set_preconditioner(PrecSetup setup, PrecSolve solve);
  /// Integrates to tout; returns the time reached (< tout when a root was found, then root_found() is true).
  double advance(double tout, std::vector<double>& y);
  bool root_found() const { return root_hit_; }
  std::vector<int> root_info() const;
  CvodeStats stats() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> p_;
  bool root_hit_ = false;
};

}  // namespace granulate::pbm
