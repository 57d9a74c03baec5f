/*
 * skyhook_onoff.c — an example skyloop control law written in C: Karnopp's on-off
 * skyhook with a proportional current, one damper at a time.
 *
 * For the damper at station j (right-1, right-7, left-1, left-7) the law looks at the
 * body's vertical velocity above the station, v_b = z' + x_j * pitch' + y_j * roll'
 * (docs/design.md §3: x_j toward axle 7, y = +d_r on the right track, -d_l on the left),
 * and at the damper's extension rate v_rel = v_b - z_u' (the wheel's vertical rate).
 * When v_b * v_rel > 0 the damper's force -c * v_rel opposes the body's motion, as a
 * damper hooked to the sky would, and the law asks for current in proportion to |v_b|:
 *     i = min(i_max, gain * |v_b|);
 * otherwise the damper would push the body along, and the law asks for 0 A.
 *
 * Parameters (RON, all optional): (gain_a_per_m_s: 20.0) — A per m/s of body velocity.
 * The station coordinates, half tracks and i_max come from the vehicle configuration the
 * controller passes to skyloop_law_create.
 *
 * Build and use (from the repository root):
 *   cc -std=c11 -O2 -fPIC -shared -I services/law-abi/include \
 *      -o /opt/skyloop/laws/libskyloop_law_skyhook_onoff.so services/laws/c/skyhook_onoff.c
 *   skyloop law swap --law /opt/skyloop/laws/libskyloop_law_skyhook_onoff.so
 * (with /opt/skyloop/laws among the controller's plugin_dirs).
 *
 * The step allocates nothing, takes no lock and makes no system call: it reads the
 * input, computes four numbers and writes them. The law is stateless, and declares it
 * (SKYLOOP_LAW_STATELESS).
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "skyloop_law.h"

/* Stations of the four dampers (right-1, right-7, left-1, left-7). */
static const int DAMPER_STATION[SKYLOOP_LAW_DAMPERS] = {0, 6, 7, 13};

typedef struct law {
    double station_x_m[SKYLOOP_LAW_DAMPERS]; /* longitudinal coordinate of each damper */
    double station_y_m[SKYLOOP_LAW_DAMPERS]; /* lateral coordinate: +d_r right, -d_l left */
    double gain_a_per_m_s;
    double max_current_a;
} law;

uint32_t skyloop_law_abi_version(void) { return SKYLOOP_LAW_ABI_VERSION; }
skyloop_law_str skyloop_law_name(void) { return skyloop_law_str_from("skyhook-onoff"); }
skyloop_law_str skyloop_law_version(void) { return skyloop_law_str_from("1.0.0"); }
uint64_t skyloop_law_allocations(void) { return 0; }

/* The law has no memory (its currents depend on the tick's estimate alone): it says so,
 * so that a recording of it can be replayed from any keyframe. */
SKYLOOP_LAW_STATELESS()

/* A NUL-terminated copy of a borrowed string (creation may allocate). */
static char *copy_of(skyloop_law_str s) {
    char *text = malloc(s.len + 1);
    if (text != NULL) {
        if (s.len > 0) {
            memcpy(text, s.ptr, s.len);
        }
        text[s.len] = '\0';
    }
    return text;
}

/* The number after `key:` in `text` (RON as the controller writes it), or `fallback`
 * when the key is absent. Returns 0 when the text after the key is not a number. */
static int number_after(const char *text, const char *key, double fallback, double *out) {
    const char *at = strstr(text, key);
    if (at == NULL) {
        *out = fallback;
        return 1;
    }
    at += strlen(key);
    while (*at == ' ' || *at == ':' || *at == '(') {
        at++;
    }
    char *end = NULL;
    double value = strtod(at, &end);
    if (end == at || !isfinite(value)) {
        return 0;
    }
    *out = value;
    return 1;
}

/* The `index`-th number of the tuple after `key:`, e.g. axle_x_m:(-2.982,...). */
static int tuple_item(const char *text, const char *key, int index, double *out) {
    const char *at = strstr(text, key);
    if (at == NULL) {
        return 0;
    }
    at = strchr(at, '(');
    if (at == NULL) {
        return 0;
    }
    at++;
    for (int i = 0;; i++) {
        char *end = NULL;
        double value = strtod(at, &end);
        if (end == at) {
            return 0;
        }
        if (i == index) {
            *out = value;
            return isfinite(value);
        }
        at = end;
        while (*at == ' ' || *at == ',') {
            at++;
        }
    }
}

void *skyloop_law_create(skyloop_law_str vehicle_ron, skyloop_law_str params_ron,
                         skyloop_law_str params_origin, skyloop_law_message *error) {
    char *vehicle = copy_of(vehicle_ron);
    char *params = copy_of(params_ron);
    law *l = calloc(1, sizeof(law));
    char reason[SKYLOOP_LAW_MESSAGE_CAPACITY];
    reason[0] = '\0';
    double axle1_x = 0.0, axle7_x = 0.0, d_right = 0.0, d_left = 0.0;
    if (vehicle == NULL || params == NULL || l == NULL) {
        snprintf(reason, sizeof reason, "out of memory");
    } else if (!tuple_item(vehicle, "axle_x_m", 0, &axle1_x) ||
               !tuple_item(vehicle, "axle_x_m", 6, &axle7_x) ||
               !number_after(vehicle, "half_track_right_m", NAN, &d_right) ||
               !number_after(vehicle, "half_track_left_m", NAN, &d_left) ||
               !number_after(vehicle, "max_current_a", NAN, &l->max_current_a) ||
               !isfinite(d_right) || !isfinite(d_left) || !isfinite(l->max_current_a)) {
        snprintf(reason, sizeof reason,
                 "the vehicle configuration lacks axle_x_m, a half track or max_current_a");
    } else if (!number_after(params, "gain_a_per_m_s", 20.0, &l->gain_a_per_m_s) ||
               l->gain_a_per_m_s < 0.0) {
        snprintf(reason, sizeof reason, "%.*s: gain_a_per_m_s must be a number >= 0",
                 (int)params_origin.len, (const char *)params_origin.ptr);
    } else {
        const double x[SKYLOOP_LAW_DAMPERS] = {axle1_x, axle7_x, axle1_x, axle7_x};
        const double y[SKYLOOP_LAW_DAMPERS] = {d_right, d_right, -d_left, -d_left};
        for (int d = 0; d < SKYLOOP_LAW_DAMPERS; d++) {
            l->station_x_m[d] = x[d];
            l->station_y_m[d] = y[d];
        }
    }
    free(vehicle);
    free(params);
    if (reason[0] != '\0') {
        free(l);
        skyloop_law_message_set(error, reason);
        return NULL;
    }
    return l;
}

int32_t skyloop_law_step(void *instance, const skyloop_law_input *input,
                         skyloop_law_output *output, skyloop_law_message *error) {
    const law *l = instance;
    const double *v = input->velocity;
    for (int d = 0; d < SKYLOOP_LAW_DAMPERS; d++) {
        double body_m_s = v[SKYLOOP_LAW_HEAVE] + l->station_x_m[d] * v[SKYLOOP_LAW_PITCH] +
                          l->station_y_m[d] * v[SKYLOOP_LAW_ROLL];
        double relative_m_s = body_m_s - v[SKYLOOP_LAW_WHEEL0 + DAMPER_STATION[d]];
        if (!isfinite(body_m_s) || !isfinite(relative_m_s)) {
            skyloop_law_message_set(error, "skyhook-onoff: the estimate is not finite");
            return SKYLOOP_LAW_STEP_ERROR;
        }
        double current_a = 0.0;
        if (body_m_s * relative_m_s > 0.0) {
            current_a = fmin(l->max_current_a, l->gain_a_per_m_s * fabs(body_m_s));
        }
        output->current_a[d] = current_a;
    }
    return SKYLOOP_LAW_STEP_OK;
}

void skyloop_law_destroy(void *instance) { free(instance); }
