# simavr harness for running firmware/triggerbox in tests: `make -C tests/harness`
CC      ?= gcc
CFLAGS  ?= -O2 -Wall -Wextra
# spell libraries out: Debian's simavr .pc files are broken without libelf-dev/libgl-dev
LDLIBS   = -lsimavr -lutil

harness: harness.c Makefile
	$(CC) $(CFLAGS) -I/usr/include/simavr -o $@ $< $(LDLIBS)

.PHONY: clean
clean:
	rm -f harness
