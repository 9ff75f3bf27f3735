/*
 * FMU state of a hydrocomp FMU: snapshots of the instance values, their serialization.
 */
#include "hc_instance.h"

#include <stdlib.h>
#include <string.h>

/* ------------------------------------------------------------------------------------------
 * FMU state
 */

int hc_get_state(Instance *c, const char *function, void **state)
{
    Values *copy;
    CHECK(c, function, M_ANY & ~M_ERR);
    if (state == NULL) {
        return hc_fail(c, "%s: null argument", function);
    }
    copy = (Values *)(*state);
    if (copy == NULL) {
        copy = (Values *)calloc(1, sizeof(Values));
        if (copy == NULL) {
            return hc_fail(c, "%s: out of memory", function);
        }
    } else if (copy->magic != HC_STATE_MAGIC) {
        return hc_fail(c, "%s: the given FMU state was not made by this FMU", function);
    }
    *copy = c->v;
    *state = copy;
    return ST_OK;
}

int hc_set_state(Instance *c, const char *function, const void *state)
{
    const Values *copy = (const Values *)state;
    CHECK(c, function, M_ANY);
    if (copy == NULL || copy->magic != HC_STATE_MAGIC) {
        return hc_fail(c, "%s: the given FMU state was not made by this FMU", function);
    }
    c->v = *copy;
    hc_invalidate(c);
    return ST_OK;
}

int hc_free_state(Instance *c, const char *function, void **state)
{
    CHECK(c, function, M_ANY);
    if (state == NULL) {
        return ST_OK;
    }
    if (*state != NULL) {
        ((Values *)(*state))->magic = 0;
        free(*state);
        *state = NULL;
    }
    return ST_OK;
}

int hc_serialize_state(Instance *c, const char *function, const void *state,
                       unsigned char *bytes, size_t size)
{
    const Values *copy = (const Values *)state;
    CHECK(c, function, M_ANY);
    if (copy == NULL || copy->magic != HC_STATE_MAGIC || bytes == NULL) {
        return hc_fail(c, "%s: the given FMU state was not made by this FMU", function);
    }
    if (size != sizeof(Values)) {
        return hc_fail(c, "%s: the buffer has %lu bytes, %lu needed", function,
                       (unsigned long)size, (unsigned long)sizeof(Values));
    }
    memcpy(bytes, copy, sizeof(Values));
    return ST_OK;
}

int hc_deserialize_state(Instance *c, const char *function, const unsigned char *bytes,
                         size_t size, void **state)
{
    Values copy;
    CHECK(c, function, M_ANY);
    if (bytes == NULL || state == NULL || size != sizeof(Values)) {
        return hc_fail(c, "%s: %lu bytes are not a serialized state of this FMU", function,
                       (unsigned long)size);
    }
    memcpy(&copy, bytes, sizeof(Values));
    if (copy.magic != HC_STATE_MAGIC || copy.mode > MODE_ERROR) {
        return hc_fail(c, "%s: the bytes are not a serialized state of this FMU", function);
    }
    if (*state == NULL) {
        *state = calloc(1, sizeof(Values));
        if (*state == NULL) {
            return hc_fail(c, "%s: out of memory", function);
        }
    }
    memcpy(*state, &copy, sizeof(Values));
    return ST_OK;
}
