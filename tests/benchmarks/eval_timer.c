/* The CPU time of one right-hand side evaluation of a column core library (nhfmu.fmu.core.sources'
 * libnhfmu_core_N{N}.so), for tests/benchmarks/bench_large_n.py: without the ctypes call of each
 * evaluation, which costs more than the evaluation itself for small N.
 *
 *   eval_timer LIBRARY N SECONDS p_1 ... p_P     (the parameters in value-reference order)
 *
 * prints the microseconds per nh_column_evaluate (state derivative only) at a fixed bent state,
 * the fastest of five rounds of about SECONDS / 5 each. */
#define _POSIX_C_SOURCE 199309L
#include <dlfcn.h>
#include <stdio.h>
#include <stdlib.h>
#include <time.h>

typedef void* (*CreateFn)(const double*, char*, size_t);
typedef int (*EvaluateFn)(void*, const double*, double*, double*);

static double cpu_seconds(void)
{
    struct timespec t;
    clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
    return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec;
}

int main(int argc, char** argv)
{
    if (argc < 5) {
        fprintf(stderr, "usage: %s LIBRARY N SECONDS PARAMETERS...\n", argv[0]);
        return 2;
    }
    void* library = dlopen(argv[1], RTLD_NOW | RTLD_LOCAL);
    if (library == NULL) {
        fprintf(stderr, "%s\n", dlerror());
        return 1;
    }
    int N = atoi(argv[2]), count = argc - 4;
    double budget = atof(argv[3]);
    double* parameters = malloc((size_t)count * sizeof(double));
    int nz = 2 * N + 3;
    double* z = calloc((size_t)nz, sizeof(double));
    double* dz = calloc((size_t)nz, sizeof(double));
    if (parameters == NULL || z == NULL || dz == NULL) return 1;
    for (int i = 0; i < count; i++) parameters[i] = atof(argv[4 + i]);
    char message[16384];
    CreateFn create = (CreateFn)(size_t)dlsym(library, "nh_column_create");
    EvaluateFn evaluate = (EvaluateFn)(size_t)dlsym(library, "nh_column_evaluate");
    if (create == NULL || evaluate == NULL) return 1;
    void* column = create(parameters, message, sizeof message);
    if (column == NULL) {
        fprintf(stderr, "%s\n", message);
        return 1;
    }
    for (int i = 0; i < N; i++) {
        z[i] = 0.01 * (i % 7 - 3);
        z[N + 1 + i] = 0.1 * (i % 5 - 2);
    }
    double best = 1e300, sink = 0.0;
    for (int round = 0; round < 5; round++) {
        long reps = 0;
        double start = cpu_seconds(), now = start;
        while (now - start < budget / 5.0) {
            for (int k = 0; k < 100; k++) {
                z[0] += 1e-13; /* a fresh state: nothing for the compiler to hoist */
                if (evaluate(column, z, dz, NULL) != 0) return 1;
                sink += dz[N + 1];
            }
            reps += 100;
            now = cpu_seconds();
        }
        double per = (now - start) / (double)reps;
        if (per < best) best = per;
    }
    printf("%.6f %g\n", 1e6 * best, sink);
    return 0;
}
