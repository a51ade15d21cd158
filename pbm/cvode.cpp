#include "granulate/pbm/cvode.hpp"

#include <cvode/cvode.h>
#include <nvector/nvector_serial.h>
#include <sundials/sundials_context.h>
#include <sunlinsol/sunlinsol_dense.h>
#include <sunlinsol/sunlinsol_spgmr.h>
#include <sunmatrix/sunmatrix_dense.h>

#include <cstdlib>
#include <cstdio>
#include <cstring>
#include <exception>

namespace granulate::pbm {

std::string cvode_flag_name(int flag) {
  // Codes this SUNDIALS version's CVodeGetReturnFlagName does not name (it answers "NONE").
  if (flag == CV_CONSTR_FAIL) return "CV_CONSTR_FAIL";
#ifdef CV_NLS_FAIL
  if (flag == CV_NLS_FAIL) return "CV_NLS_FAIL";
#endif
  char* name = CVodeGetReturnFlagName(flag);  // malloc'ed by SUNDIALS: the caller frees it
  std::string flag_name = name ? name : "?";
  std::free(name);
  if (flag_name == "NONE" || flag_name.empty()) flag_name = "unknown CVODE code " + std::to_string(flag);
  return flag_name;
}

namespace {
void check(int flag, const char* fn, double t = 0) {
  if (flag >= 0) return;
  const std::string flag_name = cvode_flag_name(flag);
  throw CvodeError(std::string(fn) + " failed with code " + std::to_string(flag) + " (" + flag_name + ") at t = " + std::to_string(t) + " s");
}
}  // namespace

struct Cvode::Impl {
  std::size_t n;
  Rhs f;
  Roots g;
  int nroot = 0;
  PrecSetup psetup;
  PrecSolve psolve;
  LinearSolver ls_kind;
  SUNContext ctx = nullptr;
  void* mem = nullptr;
  N_Vector y = nullptr, atol = nullptr, cons = nullptr;
  SUNMatrix A = nullptr;
  SUNLinearSolver LS = nullptr;
  std::exception_ptr error;
  bool initialised = false;

  static int rhs(sunrealtype t, N_Vector y, N_Vector yd, void* user) {
    auto* self = static_cast<Impl*>(user);
    try {
      self->f(t, N_VGetArrayPointer(y), N_VGetArrayPointer(yd));
      return 0;
    } catch (...) {
      self->error = std::current_exception();
      return -1;  // unrecoverable
    }
  }
  static int prec_setup(sunrealtype t, N_Vector y, N_Vector, sunbooleantype jok, sunbooleantype* jcur, sunrealtype gamma, void* user) {
    auto* self = static_cast<Impl*>(user);
    try {
      self->psetup(t, N_VGetArrayPointer(y), gamma, jok == SUNTRUE);
      *jcur = jok ? SUNFALSE : SUNTRUE;
      return 0;
    } catch (...) {
      self->error = std::current_exception();
      return -1;
    }
  }
  static int prec_solve(sunrealtype, N_Vector, N_Vector, N_Vector r, N_Vector z, sunrealtype, sunrealtype, int, void* user) {
    auto* self = static_cast<Impl*>(user);
    try {
      self->psolve(N_VGetArrayPointer(r), N_VGetArrayPointer(z));
      return 0;
    } catch (...) {
      self->error = std::current_exception();
      return -1;
    }
  }
  /// CVODE's own error messages: none when a callback of ours threw (a stop request or our error, which
  /// the caller reports itself); CVODE's wording otherwise, on stderr as CVODE would print it.
  static void on_error(int code, const char* module, const char* function, char* msg, void* user) {
    auto* self = static_cast<Impl*>(user);
    if (self->error) return;
    std::fprintf(stderr, "[%s ERROR]  %s (%d)\n  %s\n", module, function, code, msg);
  }
  static int roots(sunrealtype t, N_Vector y, sunrealtype* gout, void* user) {
    auto* self = static_cast<Impl*>(user);
    self->g(t, N_VGetArrayPointer(y), gout);
    return 0;
  }
  ~Impl() {
    if (mem) CVodeFree(&mem);
    if (LS) SUNLinSolFree(LS);
    if (A) SUNMatDestroy(A);
    if (y) N_VDestroy(y);
    if (atol) N_VDestroy(atol);
    if (cons) N_VDestroy(cons);
    if (ctx) SUNContext_Free(&ctx);
  }
};

Cvode::Cvode(std::size_t n, Rhs f, LinearSolver ls) : p_(std::make_unique<Impl>()) {
  p_->n = n;
  p_->f = std::move(f);
  p_->ls_kind = ls;
  check(SUNContext_Create(nullptr, &p_->ctx), "SUNContext_Create");
  p_->y = N_VNew_Serial(sunindextype(n), p_->ctx);
  p_->atol = N_VNew_Serial(sunindextype(n), p_->ctx);
  if (!p_->y || !p_->atol) throw CvodeError("N_VNew_Serial failed (out of memory?)");
  N_VConst(0.0, p_->y);
  p_->mem = CVodeCreate(CV_BDF, p_->ctx);
  if (!p_->mem) throw CvodeError("CVodeCreate failed");
}

Cvode::~Cvode() = default;

void Cvode::init(double t0, const std::vector<double>& y0) {
  if (y0.size() != p_->n) throw CvodeError("Cvode::init: state size mismatch");
  std::memcpy(N_VGetArrayPointer(p_->y), y0.data(), y0.size() * sizeof(double));
  if (!p_->initialised) {
    check(CVodeInit(p_->mem, Impl::rhs, t0, p_->y), "CVodeInit", t0);
    check(CVodeSetUserData(p_->mem, p_.get()), "CVodeSetUserData", t0);
    check(CVodeSetErrHandlerFn(p_->mem, Impl::on_error, p_.get()), "CVodeSetErrHandlerFn", t0);
    if (p_->ls_kind == LinearSolver::Dense) {
      p_->A = SUNDenseMatrix(sunindextype(p_->n), sunindextype(p_->n), p_->ctx);
      p_->LS = SUNLinSol_Dense(p_->y, p_->A, p_->ctx);
    } else {
      p_->LS = SUNLinSol_SPGMR(p_->y, SUN_PREC_NONE, 0, p_->ctx);
    }
    if (!p_->LS) throw CvodeError("linear solver creation failed");
    check(CVodeSetLinearSolver(p_->mem, p_->LS, p_->A), "CVodeSetLinearSolver", t0);
    p_->initialised = true;
  } else {
    check(CVodeReInit(p_->mem, t0, p_->y), "CVodeReInit", t0);
  }
}

void Cvode::tolerances(double rtol, const std::vector<double>& atol) {
  if (atol.size() != p_->n) throw CvodeError("Cvode::tolerances: one absolute tolerance per component expected");
  std::memcpy(N_VGetArrayPointer(p_->atol), atol.data(), atol.size() * sizeof(double));
  check(CVodeSVtolerances(p_->mem, rtol, p_->atol), "CVodeSVtolerances");
}

void Cvode::nonnegative() {
  if (!p_->cons) p_->cons = N_VNew_Serial(sunindextype(p_->n), p_->ctx);
  N_VConst(1.0, p_->cons);  // 1: y_i >= 0
  check(CVodeSetConstraints(p_->mem, p_->cons), "CVodeSetConstraints");
}

void Cvode::set_preconditioner(PrecSetup setup, PrecSolve solve) {
  if (p_->ls_kind != LinearSolver::Spgmr) return;  // only the iterative solver uses a preconditioner
  p_->psetup = std::move(setup);
  p_->psolve = std::move(solve);
  check(SUNLinSol_SPGMRSetPrecType(p_->LS, SUN_PREC_LEFT), "SUNLinSol_SPGMRSetPrecType");
  check(CVodeSetPreconditioner(p_->mem, Impl::prec_setup, Impl::prec_solve), "CVodeSetPreconditioner");
}

void Cvode::set_max_steps(long n) { check(CVodeSetMaxNumSteps(p_->mem, n), "CVodeSetMaxNumSteps"); }

void Cvode::set_roots(int nroot, Roots g) {
  p_->g = std::move(g);
  p_->nroot = nroot;
  check(CVodeRootInit(p_->mem, nroot, nroot > 0 ? Impl::roots : nullptr), "CVodeRootInit");
}

double Cvode::advance(double tout, std::vector<double>& y) {
  double t = 0;
  p_->error = nullptr;
  const int flag = CVode(p_->mem, tout, p_->y, &t, CV_NORMAL);
  if (p_->error) std::rethrow_exception(p_->error);
  check(flag, "CVode", t);
  root_hit_ = flag == CV_ROOT_RETURN;
  y.assign(N_VGetArrayPointer(p_->y), N_VGetArrayPointer(p_->y) + p_->n);
  return t;
}

std::vector<int> Cvode::root_info() const {
  std::vector<int> info(std::size_t(p_->nroot), 0);
  if (p_->nroot > 0) check(CVodeGetRootInfo(p_->mem, info.data()), "CVodeGetRootInfo");
  return info;
}

CvodeStats Cvode::stats() const {
  CvodeStats s;
  check(CVodeGetNumSteps(p_->mem, &s.steps), "CVodeGetNumSteps");
  check(CVodeGetNumRhsEvals(p_->mem, &s.rhs_evals), "CVodeGetNumRhsEvals");
  check(CVodeGetNumErrTestFails(p_->mem, &s.err_test_fails), "CVodeGetNumErrTestFails");
  check(CVodeGetNumNonlinSolvConvFails(p_->mem, &s.nonlin_fails), "CVodeGetNumNonlinSolvConvFails");
  check(CVodeGetNumJacEvals(p_->mem, &s.jac_evals), "CVodeGetNumJacEvals");
  check(CVodeGetNumLinIters(p_->mem, &s.lin_iters), "CVodeGetNumLinIters");
  check(CVodeGetNumGEvals(p_->mem, &s.roots_found), "CVodeGetNumGEvals");
  return s;
}

}  // namespace granulate::pbm
