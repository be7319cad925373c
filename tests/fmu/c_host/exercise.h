/* What the C exercisers of the suite share (native_exercise.c, fmi3_exercise.c,
 * controller_exercise.c): the count of failed expectations, EXPECT, LOAD, and loading the FMU's
 * binary from its unzipped folder given on the command line.
 *
 *   <exercise> <unzipped-fmu-dir> <modelIdentifier> <guid or instantiationToken>
 *
 * Include it after the FMI header of the exerciser's version (its function types name##TYPE). */
#ifndef NHFMU_EXERCISE_H
#define NHFMU_EXERCISE_H

#include <dlfcn.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static int failures = 0;

/* a call that does not return the expected status is a failure, printed with its line */
#define EXPECT(call, status)                                                                  \
    do {                                                                                      \
        int got_ = (int)(call);                                                               \
        if (got_ != (int)(status)) {                                                          \
            fprintf(stderr, "line %d: %s gave %d, not %d\n", __LINE__, #call, got_, (status)); \
            failures++;                                                                       \
        }                                                                                     \
    } while (0)

/* the FMI function `name` of the binary `lib`, declared with the FMI header's type; main returns 2
 * without it */
#define LOAD(name) name##TYPE* name = (name##TYPE*)dlsym(lib, #name); \
    if (!name) { fprintf(stderr, "missing %s\n", #name); return 2; }

/* the FMU's binary <dir>/binaries/<platform>/<modelIdentifier>.so of the command line, dlopened;
 * NULL (with the usage or dlopen's message) when there is none */
static void* open_binary(int argc, char** argv, const char* platform, const char* token)
{
    if (argc < 4) {
        fprintf(stderr, "usage: %s dir modelIdentifier %s\n", argv[0], token);
        return NULL;
    }
    char path[4096];
    snprintf(path, sizeof path, "%s/binaries/%s/%s.so", argv[1], platform, argv[2]);
    void* lib = dlopen(path, RTLD_NOW | RTLD_LOCAL);
    if (!lib) fprintf(stderr, "dlopen failed: %s\n", dlerror());
    return lib;
}

#endif
