/*
 * Replays saved fuzzer inputs through tests/c/fuzz.c without libFuzzer, so the
 * findings of `make fuzz` stay fixed in `make test` (gcc, sanitizers). Each
 * argument is one input file; the harness aborts on a finding.
 *
 *   gcc -fsanitize=address,undefined -I generated/c tests/c/fuzz_replay.c tests/c/fuzz.c generated/c/pmleg.c -lm
 */
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

int main(int argc, char **argv)
{
    static uint8_t buf[1 << 16];
    int k;
    for (k = 1; k < argc; ++k) {
        FILE *fp = fopen(argv[k], "rb");
        size_t n;
        if (fp == NULL) {
            fprintf(stderr, "cannot open %s\n", argv[k]);
            return 2;
        }
        n = fread(buf, 1, sizeof buf, fp);
        fclose(fp);
        LLVMFuzzerTestOneInput(buf, n);
        printf("ok %s\n", argv[k]);
    }
    return 0;
}
