/* Shared assertion scaffolding of the C ABI tests (every test_*.c here): CHECK counts and reports a
 * failed condition, CHECK_STATUS a status other than the expected one, with the library's
 * last-error text. Each test prints `checks` and `failures` and exits non-zero on failures. */
#ifndef PHYSIINTER_TEST_CHECK_H
#define PHYSIINTER_TEST_CHECK_H

#include "physiinter.h"

#include <stddef.h>
#include <stdio.h>
#include <string.h>

static int failures = 0;
static int checks = 0;

#define CHECK(cond)                                                                        \
    do {                                                                                   \
        checks++;                                                                          \
        if (!(cond)) {                                                                     \
            failures++;                                                                    \
            fprintf(stderr, "%s:%d: CHECK failed: %s\n", __FILE__, __LINE__, #cond);       \
        }                                                                                  \
    } while (0)

#define CHECK_STATUS(expr, expected)                                                       \
    do {                                                                                   \
        physiinter_status st_ = (expr);                                                    \
        checks++;                                                                          \
        if (st_ != (expected)) {                                                           \
            char msg_[1024] = "";                                                          \
            size_t n_ = 0;                                                                 \
            physiinter_last_error_message(msg_, sizeof msg_, &n_);                         \
            failures++;                                                                    \
            fprintf(stderr, "%s:%d: %s returned %u, expected %u (last error: %s)\n",      \
                    __FILE__, __LINE__, #expr, (unsigned)st_, (unsigned)(expected), msg_); \
        }                                                                                  \
    } while (0)

/* This thread's last error text contains `needle` (printed to stderr when it does not). */
static inline int last_error_has(const char *needle) {
    char msg[1024] = "";
    size_t n = 0;
    physiinter_last_error_message(msg, sizeof msg, &n);
    if (strstr(msg, needle) == NULL) {
        fprintf(stderr, "   last error \"%s\" lacks \"%s\"\n", msg, needle);
        return 0;
    }
    return 1;
}

#endif
