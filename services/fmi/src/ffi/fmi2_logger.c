/*
 * fmi2_logger.c — skyloop's FMI 2.0 logger callback. FMI 2.0's fmi2CallbackLogger is a
 * variadic C function (a printf-style format and its arguments), which stable Rust cannot
 * define. This shim formats the message with vsnprintf into a buffer on its stack and
 * hands the text to the Rust function that is the first field of the environment
 * (services/fmi/src/messages.rs, `Environment`), which copies it into the instance's
 * preallocated message ring.
 *
 * It allocates nothing for ordinary formats (glibc's vsnprintf may allocate for wide
 * strings, %ls, or very large precisions); the text is cut at the buffer's size.
 */
#include <stdarg.h>
#include <stddef.h>
#include <stdio.h>

/* Mirrors the head of the Rust `Environment` (repr(C)): its first field. */
struct skyloop_environment {
    void (*sink)(void *env, int status, const char *category, const char *text, size_t len);
};

/* Matches fmi2CallbackLogger (fmi2FunctionTypes.h), with fmi2Status as int. */
void skyloop_fmi2_logger(void *componentEnvironment, const char *instanceName, int status,
                         const char *category, const char *message, ...) {
    (void)instanceName;
    struct skyloop_environment *env = componentEnvironment;
    if (env == NULL || env->sink == NULL) {
        return;
    }
    char text[512];
    size_t len = 0;
    if (message != NULL) {
        va_list args;
        va_start(args, message);
        int n = vsnprintf(text, sizeof text, message, args);
        va_end(args);
        if (n > 0) {
            len = (size_t)n < sizeof text ? (size_t)n : sizeof text - 1;
        }
    }
    text[len] = '\0';
    env->sink(componentEnvironment, status, category, text, len);
}
