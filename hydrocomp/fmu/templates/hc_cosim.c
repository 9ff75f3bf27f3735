/*
 * Co-simulation step of a hydrocomp FMU: integrates the model over one communication step
 * with the one-step integrator of hc_solver.c, inputs held constant.
 */
#include "hc_instance.h"

#include <math.h>
#include <string.h>

static int solver_rhs(void *context, double t, const double *x, double *dx)
{
    return hc_eval_ode((Instance *)context, t, x, dx);
}

static int solver_jacobian(void *context, double t, const double *x, double *dfdx,
                           double *dfdt)
{
    Instance *c = (Instance *)context;
    hc_set_arguments(c, t, x);
    c->res[0] = dfdx;
    c->res[1] = dfdt;
    return HC_FUNCTION_JAC(c->arg, c->res, c->iw, c->w, 0);
}

/* ------------------------------------------------------------------------------------------
 * co-simulation
 */

int hc_do_step(Instance *c, const char *function, double current, double step)
{
    double t0, end = current + step, t, tolerance;
    long steps0, rejected0, rhs0;
    /* the instance is checked before anything of it is read */
    if (!hc_allowed(c, function, M_STEP)) {
        return ST_ERROR;
    }
    t0 = c->v.time;
    if (c->kind != KIND_CS) {
        return hc_fail(c, "%s is a co-simulation function; this is a model exchange instance",
                       function);
    }
    if (!isfinite(current) || !isfinite(step) || !(step > 0.0)) {
        return hc_fail(c, "%s: communication point %g and step size %g must be finite, the step "
                          "positive", function, current, step);
    }
    /* rounding of the importer's time arithmetic: relative to the time, never more than a
     * fraction of the step (a huge step must not excuse a communication point far away) */
    tolerance = fmin(1e-9 * fmax(fabs(t0), 1.0), 1e-3 * step);
    if (fabs(current - t0) > tolerance) {
        return hc_fail(c, "%s: communication point %.17g differs from the time of the FMU "
                          "%.17g", function, current, t0);
    }
    /* fail at once rather than after HC_MAX_STEPS steps of a degenerate step bound */
    if (c->v.s[1] > 0.0 && step / c->v.s[1] > (double)HC_MAX_STEPS) {
        return hc_fail(c, "%s: step %g with cosim.max_step = %g needs more than %ld internal "
                          "steps; raise cosim.max_step or shorten the step", function, step,
                       c->v.s[1], (long)HC_MAX_STEPS);
    }
    memcpy(c->x_saved, c->v.x, sizeof(c->x_saved));
    c->solver.n = HC_NX;
    c->solver.scheme = HC_SCHEME;
    c->solver.rhs = solver_rhs;
    c->solver.jacobian = solver_jacobian;
    c->solver.context = c;
    c->solver.nominal = hc_nominal;
    c->solver.rtol = c->v.s[0];
    c->solver.max_step = c->v.s[1];
    c->solver.step = c->v.step;
    c->solver.max_steps = HC_MAX_STEPS;
    c->solver.work = c->solver_work;
    c->solver.pivots = c->pivots;
    steps0 = c->solver.n_steps;
    rejected0 = c->solver.n_rejected;
    rhs0 = c->solver.n_rhs;
    hc_invalidate(c);
    /* integrate piecewise so that the discontinuities of time tables fall on segment ends */
    t = current;
    while (t < end) {
        double stop = hc_next_breakpoint(t);
        if (!(stop < end - 1e-10 * step)) {
            stop = end;
        }
        if (hc_solver_integrate(&c->solver, t, stop, c->v.x) != 0) {
            memcpy(c->v.x, c->x_saved, sizeof(c->x_saved));
            return hc_fail(c, "%s from t = %.17g by %g failed: %s", function, current, step,
                           c->solver.message);
        }
        t = stop;
    }
    c->v.time = end;
    c->v.step = c->solver.step;
    hc_log(c, ST_OK, CAT_SOLVER,
                "%s to t = %.17g: %ld steps, %ld rejected, %ld evaluations, next step %.3g",
                function, c->v.time, c->solver.n_steps - steps0,
                c->solver.n_rejected - rejected0, c->solver.n_rhs - rhs0, c->v.step);
    return ST_OK;
}
