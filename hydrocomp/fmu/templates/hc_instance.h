/*
 * Private interface shared by the translation units of a hydrocomp FMU.
 *
 * The model equations come from CasADi-generated code (<identifier>_model.c); sizes, value
 * references, start values and names come from hc_config.h.  HC_FMI_VERSION (2 or 3) in
 * hc_config.h selects the API.  Value-reference layout:
 *
 *   0 time | states | der(states) | inputs | parameters | integrator settings | outputs
 *
 * where "outputs" (HC_NY of them) are the FMI outputs followed by the local variables chosen
 * at export, all computed by the generated `out` function.
 *
 * Every instance owns all its memory (no global mutable state), calls outside the FMI state
 * machine and non-finite values are rejected with an error status and a log message.
 *
 * The files, one concern each:
 *
 *   hc_fmu.c     instance life cycle, logging, state-machine checks, model evaluation,
 *                getting and setting values
 *   hc_me.c      model exchange: time, states, derivatives, nominals, directional derivatives
 *   hc_state.c   FMU state snapshots and their serialization
 *   hc_cosim.c   the co-simulation step (integrator in hc_solver.c)
 *   hc_fmi2.c    the fmi2* API (compiled for FMI 2.0 FMUs only)
 *   hc_fmi3.c, hc_fmi3_unsupported.c   the fmi3* API (compiled for FMI 3.0 FMUs only)
 *
 * The functions shared between the files are declared here and prefixed hc_; the fmi2* and
 * fmi3* functions are the only exported symbols.
 */
#ifndef HC_INSTANCE_H
#define HC_INSTANCE_H

#include "hc_config.h"
#include "hc_solver.h"

#include <stddef.h>

#if HC_FMI_VERSION == 2
#include "fmi2Functions.h"
#elif HC_FMI_VERSION == 3
#include "fmi3Functions.h"
#else
#error "HC_FMI_VERSION must be 2 or 3"
#endif

#define HC_LEN(n) ((n) > 0 ? (n) : 1)

#define VR_TIME 0u
#define VR_X 1u
#define VR_DX (VR_X + HC_NX)
#define VR_U (VR_DX + HC_NX)
#define VR_P (VR_U + HC_NU)
#define VR_S (VR_P + HC_NP)
#define VR_Y (VR_S + HC_NS)
#define VR_END (VR_Y + HC_NY)

/* membership of a value reference in a group (false at compile time for an empty group) */
#define IN_X(vr) (HC_NX > 0 && (vr) >= VR_X && (vr) < VR_DX)
#define IN_DX(vr) (HC_NX > 0 && (vr) >= VR_DX && (vr) < VR_U)
#define IN_U(vr) (HC_NU > 0 && (vr) >= VR_U && (vr) < VR_P)
#define IN_P(vr) (HC_NP > 0 && (vr) >= VR_P && (vr) < VR_S)
#define IN_S(vr) (HC_NS > 0 && (vr) >= VR_S && (vr) < VR_Y)
#define IN_Y(vr) (HC_NY > 0 && (vr) >= VR_Y && (vr) < VR_END)

#define HC_MAGIC 0x68634d44u   /* marks a live instance */
#define HC_FREED 0x66726565u

/* status codes, the same numbers in FMI 2.0 and 3.0 */
#define ST_OK 0
#define ST_WARNING 1
#define ST_DISCARD 2
#define ST_ERROR 3

typedef enum {
    MODE_INSTANTIATED = 0,
    MODE_INIT,
    MODE_EVENT,
    MODE_CONTINUOUS,
    MODE_STEP,
    MODE_TERMINATED,
    MODE_ERROR
} Mode;

#define M_INST (1u << MODE_INSTANTIATED)
#define M_INIT (1u << MODE_INIT)
#define M_EVENT (1u << MODE_EVENT)
#define M_CONT (1u << MODE_CONTINUOUS)
#define M_STEP (1u << MODE_STEP)
#define M_TERM (1u << MODE_TERMINATED)
#define M_ERR (1u << MODE_ERROR)
#define M_ANY (M_INST | M_INIT | M_EVENT | M_CONT | M_STEP | M_TERM | M_ERR)
#define M_GET (M_INST | M_INIT | M_EVENT | M_CONT | M_STEP | M_TERM | M_ERR)
#define M_SET (M_INST | M_INIT | M_EVENT | M_CONT | M_STEP)

enum { KIND_ME = 0, KIND_CS = 1 };

enum { CAT_ERROR = 0, CAT_WARNING = 1, CAT_SOLVER = 2, N_CATEGORIES = 3 };

/* Everything an FMU state snapshot holds. */
typedef struct {
    unsigned magic;
    Mode mode;
    double time;
    double x[HC_LEN(HC_NX)];
    double u[HC_LEN(HC_NU)];
    double p[HC_LEN(HC_NP)];
    double s[2]; /* integrator settings: tolerance, largest step (co-simulation only) */
    double step;
    int tolerance_set; /* cosim.tolerance was set explicitly: the experiment's does not apply */
} Values;

typedef struct {
    unsigned magic;
    int kind;
    char *name;
    Values v;
    int logging_on;
    int categories[N_CATEGORIES];
#if HC_FMI_VERSION == 2
    fmi2CallbackLogger logger;
    fmi2ComponentEnvironment environment;
#else
    fmi3LogMessageCallback logger;
    fmi3InstanceEnvironment environment;
    int event_mode_used;
#endif
    double dx[HC_LEN(HC_NX)];
    double y[HC_LEN(HC_NY)];
    int dx_valid, y_valid;
    /* CasADi work memory */
    double t_arg;
    const casadi_real *arg[HC_LEN(HC_SZ_ARG)];
    casadi_real *res[HC_LEN(HC_SZ_RES)];
    casadi_int iw[HC_LEN(HC_SZ_IW)];
    casadi_real w[HC_LEN(HC_SZ_W)];
    /* directional derivatives: the nonzeros of the Jacobian's blocks, the seed and result */
    double jac_dfdx[HC_LEN(HC_NNZ_DFDX)], jac_dfdu[HC_LEN(HC_NNZ_DFDU)];
    double jac_dydx[HC_LEN(HC_NNZ_DYDX)], jac_dydu[HC_LEN(HC_NNZ_DYDU)];
    double jac_dfdt[HC_LEN(HC_NX)];
    double seed_x[HC_LEN(HC_NX)], seed_u[HC_LEN(HC_NU)];
    double sens_x[HC_LEN(HC_NX)], sens_y[HC_LEN(HC_NY)];
    /* co-simulation integrator */
    HcSolver solver;
    double x_saved[HC_LEN(HC_NX)];
    double *solver_work;
    int *solver_ints;   /* pivots, and the sparse LU's pattern */
    char message[1024];
    char escaped[2048];
} Instance;

#if defined(__GNUC__)
#define HC_PRINTF(f, a) __attribute__((format(printf, f, a)))
#else
#define HC_PRINTF(f, a)
#endif

/* Return ST_ERROR from the calling function unless `c` is a live instance in one of `modes`. */
#define CHECK(c, function, modes)                     \
    do {                                              \
        if (!hc_allowed((c), (function), (modes))) { \
            return ST_ERROR;                          \
        }                                             \
    } while (0)

/* ---- hc_fmu.c: logging and state-machine checks */

/* Log a message; errors and warnings always, solver statistics only when enabled. */
void hc_log(Instance *c, int status, int category, const char *format, ...) HC_PRINTF(4, 5);
/* Log an error, enter the Error state and return ST_ERROR. */
int hc_fail(Instance *c, const char *format, ...) HC_PRINTF(2, 3);
int hc_valid(const Instance *c);
/* Check the instance and that `function` may be called in its current state. */
int hc_allowed(Instance *c, const char *function, unsigned modes);

/* ---- hc_fmu.c: model evaluation */

void hc_set_arguments(Instance *c, double t, const double *x);
int hc_eval_ode(Instance *c, double t, const double *x, double *dx);
void hc_invalidate(Instance *c);
/* The first time-table breakpoint after t, or INFINITY. */
double hc_next_breakpoint(double t);
int hc_update_derivatives(Instance *c);
int hc_update_outputs(Instance *c);

/* ---- hc_fmu.c: getting and setting values */

int hc_get_reals(Instance *c, const char *function, const unsigned *vr, size_t n,
                 double *values);
/* All values are checked before any is written, so a rejected call changes nothing. */
int hc_set_reals(Instance *c, const char *function, const unsigned *vr, size_t n,
                 const double *values);
int hc_no_variables(Instance *c, const char *function, size_t n, const char *type);
int hc_not_supported(Instance *c, const char *function);

/* ---- hc_fmu.c: life cycle */

Instance *hc_instantiate(const char *name, int kind, const char *token,
                         void (*report)(void *, const char *), void *report_context);
void hc_free_instance(Instance *c);
int hc_set_debug_logging(Instance *c, int on, size_t n, const char *const categories[]);
int hc_enter_initialization(Instance *c, const char *function, int tolerance_defined,
                            double tolerance, double start_time);
int hc_exit_initialization(Instance *c, const char *function);
int hc_terminate(Instance *c, const char *function);
int hc_reset(Instance *c);

/* ---- hc_me.c: model exchange and directional derivatives */

int hc_check_me(Instance *c, const char *function, unsigned modes);
int hc_set_time(Instance *c, const char *function, double time);
int hc_set_states(Instance *c, const char *function, const double *x, size_t n);
int hc_get_states(Instance *c, const char *function, double *x, size_t n);
int hc_get_derivatives(Instance *c, const char *function, double *dx, size_t n);
int hc_get_nominals(Instance *c, const char *function, double *nominals, size_t n);
int hc_get_event_indicators(Instance *c, const char *function, size_t n);
int hc_directional_derivative(Instance *c, const char *function, const unsigned *unknowns,
                              size_t n_unknowns, const unsigned *knowns, size_t n_knowns,
                              const double *seed, double *sensitivity);

/* ---- hc_state.c: FMU state */

int hc_get_state(Instance *c, const char *function, void **state);
int hc_set_state(Instance *c, const char *function, const void *state);
int hc_free_state(Instance *c, const char *function, void **state);
int hc_serialize_state(Instance *c, const char *function, const void *state,
                       unsigned char *bytes, size_t size);
int hc_deserialize_state(Instance *c, const char *function, const unsigned char *bytes,
                         size_t size, void **state);

/* ---- hc_cosim.c: co-simulation */

/* Integrate from `current` by `step`, inputs held; the states are restored on failure. */
int hc_do_step(Instance *c, const char *function, double current, double step);
/* Doubles, and in n_ints the ints, of the integrator's work arrays. */
size_t hc_cosim_work_size(size_t *n_ints);

#endif /* HC_INSTANCE_H */
