/* Links the no_std staticlib into a C program and checks its answer:
   ln P(rain) + ln 1 + ln P(no rain) = ln 0.3 + ln 0.7. */
#include <math.h>
#include <stdio.h>

double sortie_smoke_log_likelihood(void);

int main(void) {
    double got = sortie_smoke_log_likelihood();
    double want = log(0.3) + log(0.7);
    if (fabs(got - want) > 1e-12) {
        printf("FAILED: %.17g, expected %.17g\n", got, want);
        return 1;
    }
    printf("NO_STD SMOKE OK %.12f\n", got);
    return 0;
}
