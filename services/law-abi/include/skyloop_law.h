/*
 * skyloop_law.h — the control-law plugin ABI of skyloop, version 1, for laws written in C
 * (or any language that can export C functions).
 *
 * A law is a shared library that exports the seven functions declared below, and
 * optionally the three state functions after them (save/restore of its state for the
 * keyframes a recording carries; a stateless law declares itself with
 * SKYLOOP_LAW_STATELESS()). The
 * skyloop controller loads it (from a sealed private copy of the file, after checking it
 * is a whole x86-64 ELF shared object), creates an instance, runs it on a few hundred
 * recent estimates (the shadow run) and, if every step passed the checks, hands it the
 * loop at a tick boundary. At every tick of the 1 kHz loop it calls skyloop_law_step
 * once, on the real-time thread.
 *
 * This header is the C spelling of services/law-abi/src/abi.rs; a test
 * (services/law-abi/tests/c_laws.rs) compiles it against the Rust layout and constants,
 * so the two cannot drift.
 *
 * The rules of the step (the controller checks each one and takes the law out at the
 * tick it breaks one, handing that very tick to the warm previous law or the safe law):
 *   - return within the step budget (controller.ron `step_budget_us`, CPU time);
 *   - do not block: no sleep, lock, I/O or other system call (a voluntary context switch
 *     during the step is a fault);
 *   - do not allocate: no malloc/calloc/realloc/free in the step, directly or through
 *     libc (strdup, printf with some formats, qsort of large arrays...). The controller
 *     counts every allocation call of its loop thread, whoever makes it;
 *   - write four finite currents within [0, i_max] A (i_max: the vehicle's
 *     max_current_a, 2 A in the reference vehicle), or return SKYLOOP_LAW_STEP_ERROR
 *     with a message.
 * What the controller cannot see: memory obtained with mmap/brk directly, a pool carved
 * out in skyloop_law_create and used in the step, work done on threads the law starts.
 *
 * Build (gcc or clang):
 *   cc -std=c11 -O2 -fPIC -shared -I services/law-abi/include \
 *      -o libskyloop_law_mylaw.so mylaw.c
 * and swap it in:  skyloop law swap --law /abs/path/libskyloop_law_mylaw.so
 * (the file must lie in one of the controller's plugin_dirs, be owned by root or the
 * controller's user and not be writable by group or others).
 */
#ifndef SKYLOOP_LAW_H
#define SKYLOOP_LAW_H

#include <stddef.h>
#include <stdint.h>
#include <string.h>

#ifdef __cplusplus
extern "C" {
#endif

/* The ABI version; skyloop_law_abi_version must return it. */
#define SKYLOOP_LAW_ABI_VERSION 1u

/* Degrees of freedom of the state: heave, pitch, roll, 14 road wheels. */
#define SKYLOOP_LAW_STATE_DOF 17
/* Dampers: right-1, right-7, left-1, left-7 (axle 1 at the front). */
#define SKYLOOP_LAW_DAMPERS 4
/* Capacity of a message buffer, bytes. */
#define SKYLOOP_LAW_MESSAGE_CAPACITY 256
/* Longest law name or version, bytes. */
#define SKYLOOP_LAW_MAX_METADATA_LEN 64

/* Status codes of skyloop_law_step. */
#define SKYLOOP_LAW_STEP_OK 0
#define SKYLOOP_LAW_STEP_ERROR 1
#define SKYLOOP_LAW_STEP_PANIC 2 /* a caught panic (Rust laws); C laws use ERROR */

/* Status codes of skyloop_law_save_state and skyloop_law_restore_state. */
#define SKYLOOP_LAW_STATE_OK 0
#define SKYLOOP_LAW_STATE_ERROR 1
#define SKYLOOP_LAW_STATE_PANIC 2 /* a caught panic (Rust laws); C laws use ERROR */

/* Indices into position[] and velocity[]. Station j (0..13: right axles 1..7, then left
 * axles 1..7) has its wheel at SKYLOOP_LAW_WHEEL0 + j. */
#define SKYLOOP_LAW_HEAVE 0
#define SKYLOOP_LAW_PITCH 1
#define SKYLOOP_LAW_ROLL 2
#define SKYLOOP_LAW_WHEEL0 3

/* What a law is given at each tick: the estimate of the vehicle's state. Positions from
 * the static equilibrium, z up; pitch positive when the rear (axle 7) rises, roll
 * positive when the right side rises. */
typedef struct skyloop_law_input {
    uint64_t tick;                            /* tick number of the estimate */
    double time_s;                            /* time since the start of the run, s */
    double position[SKYLOOP_LAW_STATE_DOF];   /* heave m, pitch rad, roll rad, wheels m */
    double velocity[SKYLOOP_LAW_STATE_DOF];   /* their rates, m/s and rad/s */
} skyloop_law_input;

/* What a law returns at each tick. */
typedef struct skyloop_law_output {
    double current_a[SKYLOOP_LAW_DAMPERS];    /* right-1, right-7, left-1, left-7, A */
} skyloop_law_output;

/* A borrowed UTF-8 string: pointer and length, no terminator. */
typedef struct skyloop_law_str {
    const uint8_t *ptr;                       /* may be NULL when len is 0 */
    size_t len;
} skyloop_law_str;

/* A fixed buffer the law writes an error message into (UTF-8, len bytes). */
typedef struct skyloop_law_message {
    uint32_t len;
    uint8_t bytes[SKYLOOP_LAW_MESSAGE_CAPACITY];
} skyloop_law_message;

/* The seven functions a law exports. */

/* Returns SKYLOOP_LAW_ABI_VERSION. */
uint32_t skyloop_law_abi_version(void);
/* The law's name (e.g. "skyhook-onoff") and its own version: static strings, 1 to 64
 * bytes, valid while the library is loaded. */
skyloop_law_str skyloop_law_name(void);
skyloop_law_str skyloop_law_version(void);
/* Creates an instance for the vehicle `vehicle_ron` (the vehicle configuration as RON)
 * with the parameters `params_ron` (RON text; empty: the law's defaults) that came from
 * `params_origin` (a file name, for messages). The strings are borrowed for the call.
 * Returns NULL with the reason in *error on failure. Runs off the real-time thread: it
 * may allocate. */
void *skyloop_law_create(skyloop_law_str vehicle_ron, skyloop_law_str params_ron,
                         skyloop_law_str params_origin, skyloop_law_message *error);
/* One tick: writes *output and returns SKYLOOP_LAW_STEP_OK, or writes *error and returns
 * SKYLOOP_LAW_STEP_ERROR. Runs on the real-time thread: the rules at the top. */
int32_t skyloop_law_step(void *instance, const skyloop_law_input *input,
                         skyloop_law_output *output, skyloop_law_message *error);
/* Frees an instance made by skyloop_law_create (off the real-time thread). */
void skyloop_law_destroy(void *instance);
/* Heap allocations the law counted itself (a Rust plugin's allocator counts them). A C
 * law may return 0: the controller counts every allocation of its loop thread anyway. */
uint64_t skyloop_law_allocations(void);

/* The optional state functions, all three or none. Without them the controller knows
 * nothing of the law's state, and a recording cannot be replayed from the middle of the
 * law's run (a plugin built before them keeps working: they are optional in version 1).
 *
 * skyloop_law_state_size: the bytes a save of the instance's state needs now; 0 says the
 *   law is STATELESS (its output depends on the tick's input alone): nothing is saved.
 * skyloop_law_save_state: writes the state into buf[0..capacity), its length into *len,
 *   returns SKYLOOP_LAW_STATE_OK; or SKYLOOP_LAW_STATE_ERROR with a message. Everything
 *   the law needs to continue bit for bit from the next tick; the format is the law's
 *   own (a copy of its fields will do: the bytes only ever go back into the same build,
 *   pinned by SHA-256).
 * Both run on the real-time thread at keyframe ticks (every 10 s by default), after the
 * tick's command was sent: the rules of the step apply (no allocation, lock or I/O). A
 * save that fails takes the law out at the next tick, as a step fault would.
 * skyloop_law_restore_state: sets the state of a freshly created instance (same vehicle,
 *   same parameters) from bytes its save wrote; SKYLOOP_LAW_STATE_ERROR with the reason
 *   when it refuses them. Runs off the real-time thread. */
size_t skyloop_law_state_size(void *instance);
int32_t skyloop_law_save_state(void *instance, uint8_t *buf, size_t capacity, size_t *len,
                               skyloop_law_message *error);
int32_t skyloop_law_restore_state(void *instance, const uint8_t *buf, size_t len,
                                  skyloop_law_message *error);

/* Helpers (header-only, allocation-free). */

/* A view of a NUL-terminated static string. */
static inline skyloop_law_str skyloop_law_str_from(const char *text) {
    skyloop_law_str s;
    s.ptr = (const uint8_t *)text;
    s.len = strlen(text);
    return s;
}

/* Replaces the message with as much of `text` as fits (cut at a UTF-8 boundary). */
static inline void skyloop_law_message_set(skyloop_law_message *m, const char *text) {
    size_t n = strlen(text);
    if (n > SKYLOOP_LAW_MESSAGE_CAPACITY) {
        n = SKYLOOP_LAW_MESSAGE_CAPACITY;
        while (n > 0 && (((unsigned char)text[n]) & 0xC0u) == 0x80u) {
            n--; /* do not cut a multi-byte character */
        }
    }
    memcpy(m->bytes, text, n);
    m->len = (uint32_t)n;
}

/* Defines the three state functions of a STATELESS law: state size 0, an empty save, and
 * a restore that accepts only an empty state. Write it once, at file scope:
 *     SKYLOOP_LAW_STATELESS()                                                        */
#define SKYLOOP_LAW_STATELESS()                                                          \
    size_t skyloop_law_state_size(void *instance) {                                      \
        (void)instance;                                                                  \
        return 0;                                                                        \
    }                                                                                    \
    int32_t skyloop_law_save_state(void *instance, uint8_t *buf, size_t capacity,        \
                                   size_t *len, skyloop_law_message *error) {            \
        (void)instance, (void)buf, (void)capacity, (void)error;                          \
        *len = 0;                                                                        \
        return SKYLOOP_LAW_STATE_OK;                                                     \
    }                                                                                    \
    int32_t skyloop_law_restore_state(void *instance, const uint8_t *buf, size_t len,    \
                                      skyloop_law_message *error) {                      \
        (void)instance, (void)buf;                                                       \
        if (len == 0) {                                                                  \
            return SKYLOOP_LAW_STATE_OK;                                                 \
        }                                                                                \
        skyloop_law_message_set(error, "the law is stateless; it was given a state");    \
        return SKYLOOP_LAW_STATE_ERROR;                                                  \
    }

#ifdef __cplusplus
}
#endif

#endif /* SKYLOOP_LAW_H */
