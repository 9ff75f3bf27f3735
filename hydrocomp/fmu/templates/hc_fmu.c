/*
 * Instance of a hydrocomp FMU: life cycle, logging, the checks of the FMI state machine,
 * model evaluation, getting and setting values (see hc_instance.h for the file layout).
 */
#include "hc_instance.h"

#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static const char *const MODE_NAMES[] = {"Instantiated", "Initialization Mode", "Event Mode",
                                         "Continuous-Time Mode", "Step Mode", "Terminated",
                                         "Error"};

static const char *const CATEGORY_NAMES[N_CATEGORIES] = {"logStatusError", "logStatusWarning",
                                                        "logSolver"};

/* ------------------------------------------------------------------------------------------
 * memory and logging
 */

/* The FMU allocates with calloc/free (canNotUseMemoryManagementFunctions="true"). */

static void emit(Instance *c, int status, int category)
{
#if HC_FMI_VERSION == 2
    /* the FMI 2.0 logger treats the message as a printf format: escape '%' */
    size_t i, j = 0;
    for (i = 0; c->message[i] != '\0' && j + 2 < sizeof(c->escaped); i++) {
        if (c->message[i] == '%') {
            c->escaped[j++] = '%';
        }
        c->escaped[j++] = c->message[i];
    }
    c->escaped[j] = '\0';
    if (c->logger != NULL) {
        c->logger(c->environment, c->name, (fmi2Status)status, CATEGORY_NAMES[category],
                  c->escaped);
    }
#else
    if (c->logger != NULL) {
        c->logger(c->environment, (fmi3Status)status, CATEGORY_NAMES[category], c->message);
    }
#endif
}

/* Log a message; errors and warnings always, solver statistics only when enabled. */
void hc_log(Instance *c, int status, int category, const char *format, ...)
{
    va_list args;
    if (category == CAT_SOLVER && !(c->logging_on && c->categories[CAT_SOLVER])) {
        return;
    }
    va_start(args, format);
    vsnprintf(c->message, sizeof(c->message), format, args);
    va_end(args);
    emit(c, status, category);
}

/* Log an error, enter the Error state and return ST_ERROR. */
int hc_fail(Instance *c, const char *format, ...)
{
    va_list args;
    va_start(args, format);
    vsnprintf(c->message, sizeof(c->message), format, args);
    va_end(args);
    emit(c, ST_ERROR, CAT_ERROR);
    c->v.mode = MODE_ERROR;
    return ST_ERROR;
}

int hc_valid(const Instance *c)
{
    return c != NULL && c->magic == HC_MAGIC;
}

/* Check the instance and that `function` may be called in its current state. */
int hc_allowed(Instance *c, const char *function, unsigned modes)
{
    if (!hc_valid(c)) {
        return 0;
    }
    if (!((1u << c->v.mode) & modes)) {
        hc_fail(c, "%s must not be called in state %s", function, MODE_NAMES[c->v.mode]);
        return 0;
    }
    return 1;
}

/* ------------------------------------------------------------------------------------------
 * model evaluation
 */

void hc_set_arguments(Instance *c, double t, const double *x)
{
    c->t_arg = t;
    c->arg[0] = &c->t_arg;
    c->arg[1] = x;
    c->arg[2] = c->v.u;
    c->arg[3] = c->v.p;
}

int hc_eval_ode(Instance *c, double t, const double *x, double *dx)
{
    hc_set_arguments(c, t, x);
    c->res[0] = dx;
    return HC_FUNCTION_ODE(c->arg, c->res, c->iw, c->w, 0);
}

void hc_invalidate(Instance *c)
{
    c->dx_valid = 0;
    c->y_valid = 0;
}

/* The first time-table breakpoint after t, or INFINITY. */
double hc_next_breakpoint(double t)
{
    int i;
    double eps = 1e-12 * fmax(1.0, fabs(t));
    for (i = 0; i < HC_NB; i++) {
        if (hc_breakpoints[i] > t + eps) {
            return hc_breakpoints[i];
        }
    }
    return INFINITY;
}

int hc_update_derivatives(Instance *c)
{
    int i;
    if (c->dx_valid) {
        return ST_OK;
    }
    if (hc_eval_ode(c, c->v.time, c->v.x, c->dx) != 0) {
        return hc_fail(c, "evaluation of the state derivatives failed at t = %.17g", c->v.time);
    }
    for (i = 0; i < HC_NX; i++) {
        if (!isfinite(c->dx[i])) {
            return hc_fail(c, "der(%s) = %g at t = %.17g: the model equations are not defined "
                              "for the current states, inputs and parameters",
                           hc_names[VR_X + i], c->dx[i], c->v.time);
        }
    }
    c->dx_valid = 1;
    return ST_OK;
}

int hc_update_outputs(Instance *c)
{
    int i;
    if (c->y_valid) {
        return ST_OK;
    }
    hc_set_arguments(c, c->v.time, c->v.x);
    c->res[0] = c->y;
    if (HC_FUNCTION_OUT(c->arg, c->res, c->iw, c->w, 0) != 0) {
        return hc_fail(c, "evaluation of the outputs failed at t = %.17g", c->v.time);
    }
    for (i = 0; i < HC_NY; i++) {
        if (!isfinite(c->y[i])) {
            return hc_fail(c, "%s = %g at t = %.17g: the model equations are not defined "
                              "for the current states, inputs and parameters",
                           hc_names[VR_Y + i], c->y[i], c->v.time);
        }
    }
    c->y_valid = 1;
    return ST_OK;
}

static void reset_values(Instance *c)
{
    int i;
    c->v.magic = HC_STATE_MAGIC;
    c->v.mode = MODE_INSTANTIATED;
    c->v.time = 0.0;
    c->v.step = 0.0;
    c->v.tolerance_set = 0;
    for (i = 0; i < HC_LEN(HC_NX); i++) {
        c->v.x[i] = HC_NX ? hc_start[VR_X + i] : 0.0;
    }
    for (i = 0; i < HC_LEN(HC_NU); i++) {
        c->v.u[i] = HC_NU ? hc_start[VR_U + i] : 0.0;
    }
    for (i = 0; i < HC_LEN(HC_NP); i++) {
        c->v.p[i] = HC_NP ? hc_start[VR_P + i] : 0.0;
    }
    for (i = 0; i < 2; i++) {
        c->v.s[i] = (i < HC_NS) ? hc_start[VR_S + i] : 0.0;
    }
    hc_invalidate(c);
}

/* ------------------------------------------------------------------------------------------
 * getting and setting values
 */

static int get_real(Instance *c, unsigned vr, double *value)
{
    int status;
    if (vr == VR_TIME) {
        *value = c->v.time;
    } else if (IN_X(vr)) {
        *value = c->v.x[vr - VR_X];
    } else if (IN_DX(vr)) {
        if ((status = hc_update_derivatives(c)) != ST_OK) {
            return status;
        }
        *value = c->dx[vr - VR_DX];
    } else if (IN_U(vr)) {
        *value = c->v.u[vr - VR_U];
    } else if (IN_P(vr)) {
        *value = c->v.p[vr - VR_P];
    } else if (IN_S(vr)) {
        *value = c->v.s[vr - VR_S];
    } else if (IN_Y(vr)) {
        if ((status = hc_update_outputs(c)) != ST_OK) {
            return status;
        }
        *value = c->y[vr - VR_Y];
    } else {
        return hc_fail(c, "there is no Float64/Real variable with value reference %u", vr);
    }
    return ST_OK;
}

/* Whether `value` may be written to `vr` now; logs and enters Error when not. */
static int check_set_real(Instance *c, const char *function, unsigned vr, double value)
{
    Mode mode = c->v.mode;
    if (vr >= VR_END) {
        return hc_fail(c, "%s: there is no Float64/Real variable with value reference %u", function,
                       vr);
    }
    if (vr == VR_TIME) {
        return hc_fail(c, "%s: time is the independent variable and cannot be set", function);
    }
    if (!isfinite(value)) {
        return hc_fail(c, "%s: %s = %g rejected, values must be finite", function, hc_names[vr],
                       value);
    }
    if (IN_X(vr)) {
        if (mode != MODE_INSTANTIATED && mode != MODE_INIT) {
            return hc_fail(c, "%s: the start value of state %s can only be set before "
                              "initialization ends%s",
                           function, hc_names[vr],
                           c->kind == KIND_ME ? "; use SetContinuousStates" : "");
        }
    } else if (IN_DX(vr) || IN_Y(vr)) {
        return hc_fail(c, "%s: %s is computed by the FMU and cannot be set", function,
                       hc_names[vr]);
    } else if (IN_P(vr) || IN_S(vr)) {
        if (mode == MODE_CONTINUOUS) {
            return hc_fail(c, "%s: parameter %s can only be changed in Event Mode, not in "
                              "Continuous-Time Mode", function, hc_names[vr]);
        }
    }
    if (value < hc_min[vr] || value > hc_max[vr]) {
        return hc_fail(c, "%s: %s %s = %g is outside its valid range [%g, %g]", function,
                       IN_U(vr) ? "input" : (IN_X(vr) ? "state" : "parameter"), hc_names[vr],
                       value, hc_min[vr], hc_max[vr]);
    }
    return ST_OK;
}

static void set_real(Instance *c, unsigned vr, double value)
{
    if (IN_X(vr)) {
        c->v.x[vr - VR_X] = value;
    } else if (IN_U(vr)) {
        c->v.u[vr - VR_U] = value;
    } else if (IN_P(vr)) {
        c->v.p[vr - VR_P] = value;
    } else if (IN_S(vr)) {
        c->v.s[vr - VR_S] = value;
        if (vr == VR_S) {
            c->v.tolerance_set = 1;
        }
    }
    hc_invalidate(c);
}

int hc_get_reals(Instance *c, const char *function, const unsigned *vr, size_t n,
                 double *values)
{
    size_t i;
    int status;
    CHECK(c, function, M_GET);
    if (n > 0 && (vr == NULL || values == NULL)) {
        return hc_fail(c, "%s: null argument", function);
    }
    for (i = 0; i < n; i++) {
        if ((status = get_real(c, vr[i], &values[i])) != ST_OK) {
            return status;
        }
    }
    return ST_OK;
}

/* All values are checked before any is written, so a rejected call changes nothing. */
int hc_set_reals(Instance *c, const char *function, const unsigned *vr, size_t n,
                 const double *values)
{
    size_t i;
    CHECK(c, function, M_SET);
    if (n > 0 && (vr == NULL || values == NULL)) {
        return hc_fail(c, "%s: null argument", function);
    }
    for (i = 0; i < n; i++) {
        if (check_set_real(c, function, vr[i], values[i]) != ST_OK) {
            return ST_ERROR;
        }
    }
    for (i = 0; i < n; i++) {
        set_real(c, vr[i], values[i]);
    }
    return ST_OK;
}

int hc_no_variables(Instance *c, const char *function, size_t n, const char *type)
{
    CHECK(c, function, M_ANY);
    if (n > 0) {
        return hc_fail(c, "%s: the FMU has no %s variables", function, type);
    }
    return ST_OK;
}

int hc_not_supported(Instance *c, const char *function)
{
    if (!hc_valid(c)) {
        return ST_ERROR;
    }
    return hc_fail(c, "%s is not supported by this FMU", function);
}

/* ------------------------------------------------------------------------------------------
 * life cycle
 */

Instance *hc_instantiate(const char *name, int kind, const char *token,
                         void (*report)(void *, const char *), void *report_context)
{
    Instance *c;
    size_t length, n_doubles, n_ints;
    if (name == NULL) {
        name = "";
    }
    if (token == NULL || strcmp(token, HC_TOKEN) != 0) {
        report(report_context, "the instantiation token does not match the modelDescription"
                               ".xml this binary was built with");
        return NULL;
    }
    if ((kind == KIND_ME && !HC_HAS_ME) || (kind == KIND_CS && !HC_HAS_CS)) {
        report(report_context, kind == KIND_ME
                                   ? "this FMU does not provide model exchange"
                                   : "this FMU does not provide co-simulation");
        return NULL;
    }
    c = (Instance *)calloc(1, sizeof(Instance));
    if (c == NULL) {
        report(report_context, "out of memory");
        return NULL;
    }
    length = strlen(name);
    c->name = (char *)calloc(length + 1, 1);
    n_doubles = hc_cosim_work_size(&n_ints);
    c->solver_work = (double *)calloc(n_doubles, sizeof(double));
    c->solver_ints = (int *)calloc(n_ints, sizeof(int));
    if (c->name == NULL || c->solver_work == NULL || c->solver_ints == NULL) {
        free(c->name);
        free(c->solver_work);
        free(c->solver_ints);
        free(c);
        report(report_context, "out of memory");
        return NULL;
    }
    memcpy(c->name, name, length + 1);
    c->magic = HC_MAGIC;
    c->kind = kind;
    c->categories[CAT_ERROR] = 1;
    c->categories[CAT_WARNING] = 1;
    c->categories[CAT_SOLVER] = 1;
    reset_values(c);
    return c;
}

void hc_free_instance(Instance *c)
{
    if (!hc_valid(c)) {
        return;
    }
    c->magic = HC_FREED;
    free(c->solver_work);
    free(c->solver_ints);
    free(c->name);
    free(c);
}

int hc_set_debug_logging(Instance *c, int on, size_t n, const char *const categories[])
{
    size_t i;
    int j, found;
    CHECK(c, "SetDebugLogging", M_ANY);
    c->logging_on = on;
    if (n == 0) {
        for (j = 0; j < N_CATEGORIES; j++) {
            c->categories[j] = 1;
        }
        return ST_OK;
    }
    if (categories == NULL) {
        return hc_fail(c, "SetDebugLogging: null categories");
    }
    for (i = 0; i < n; i++) {
        found = 0;
        for (j = 0; j < N_CATEGORIES; j++) {
            if (categories[i] != NULL && strcmp(categories[i], CATEGORY_NAMES[j]) == 0) {
                c->categories[j] = on;
                found = 1;
            }
        }
        if (!found) {
            return hc_fail(c, "SetDebugLogging: unknown log category \"%s\"",
                           categories[i] != NULL ? categories[i] : "(null)");
        }
    }
    return ST_OK;
}

int hc_enter_initialization(Instance *c, const char *function, int tolerance_defined,
                            double tolerance, double start_time)
{
    CHECK(c, function, M_INST);
    if (!isfinite(start_time)) {
        return hc_fail(c, "%s: start time %g is not finite", function, start_time);
    }
    if (tolerance_defined && c->kind == KIND_CS && HC_NS > 0 && !c->v.tolerance_set) {
        if (!(tolerance >= hc_min[VR_S] && tolerance <= hc_max[VR_S])) {
            return hc_fail(c, "%s: tolerance %g is outside the valid range [%g, %g] of %s",
                           function, tolerance, hc_min[VR_S], hc_max[VR_S],
                           hc_names[VR_S]);
        }
        c->v.s[0] = tolerance;
    }
    c->v.time = start_time;
    hc_invalidate(c);
    return ST_OK;
}

int hc_exit_initialization(Instance *c, const char *function)
{
    int status;
    CHECK(c, function, M_INIT);
    if ((status = hc_update_derivatives(c)) != ST_OK || (status = hc_update_outputs(c)) != ST_OK) {
        return status;
    }
#if HC_FMI_VERSION == 3
    if (c->kind == KIND_CS && !c->event_mode_used) {
        c->v.mode = MODE_STEP;
        return ST_OK;
    }
#endif
    c->v.mode = (c->kind == KIND_CS && HC_FMI_VERSION == 2) ? MODE_STEP : MODE_EVENT;
    return ST_OK;
}

int hc_terminate(Instance *c, const char *function)
{
    CHECK(c, function, M_EVENT | M_CONT | M_STEP);
    c->v.mode = MODE_TERMINATED;
    return ST_OK;
}

int hc_reset(Instance *c)
{
    if (!hc_valid(c)) {
        return ST_ERROR;
    }
    reset_values(c);
    return ST_OK;
}
