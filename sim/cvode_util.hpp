// RAII owners for every SUNDIALS object and flag checks (internal to sim/, not installed).
// Check throws SolverError; callers catch it outside CVODE callbacks (a callback never throws:
// it returns a code and keeps the message).
#pragma once

#include <memory>
#include <stdexcept>
#include <string>

#include <cvodes/cvodes.h>
#include <nvector/nvector_serial.h>
#include <sunlinsol/sunlinsol_dense.h>
#include <sunmatrix/sunmatrix_dense.h>

namespace uvs {
namespace cvode {

// RAII for every SUNDIALS object, and flag checks that throw (caught in Simulate, turned into
// status "failed"; never thrown through a CVODE callback).

struct SolverError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

inline void Check(int flag, const char* what) {
  if (flag < 0) throw SolverError(std::string(what) + " returned " + std::to_string(flag));
}

struct ContextDeleter {
  void operator()(SUNContext* c) const {
    SUNContext_Free(c);
    delete c;
  }
};
struct VectorDeleter {
  void operator()(_generic_N_Vector* v) const { N_VDestroy(v); }
};
struct MatrixDeleter {
  void operator()(_generic_SUNMatrix* m) const { SUNMatDestroy(m); }
};
struct SolverDeleter {
  void operator()(_generic_SUNLinearSolver* s) const { SUNLinSolFree(s); }
};
struct CvodeDeleter {
  void operator()(void* mem) const { CVodeFree(&mem); }
};

using ContextPtr = std::unique_ptr<SUNContext, ContextDeleter>;
using VectorPtr = std::unique_ptr<_generic_N_Vector, VectorDeleter>;
using MatrixPtr = std::unique_ptr<_generic_SUNMatrix, MatrixDeleter>;
using SolverPtr = std::unique_ptr<_generic_SUNLinearSolver, SolverDeleter>;
using CvodePtr = std::unique_ptr<void, CvodeDeleter>;

inline ContextPtr MakeContext() {
  auto* c = new SUNContext(nullptr);
  if (SUNContext_Create(nullptr, c) != 0) {
    delete c;
    throw SolverError("SUNContext_Create failed");
  }
  return ContextPtr(c);
}

}  // namespace cvode
}  // namespace uvs
