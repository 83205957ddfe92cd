# Build the shared library and the plain-C example from the committed sources in ../codegen.
#   make -C c_build            -> out/librtr_unicycle.so, out/example
#   make -C c_build run        -> the paper's scenario as a sampled control loop in plain C
#   make -C c_build sanitize   -> the same, built with -fsanitize=address,undefined
# Another generated build (any law, e.g. the car-like example's extended law):
#   mm-casadi codegen --scenario examples/car_like.toml --out /tmp/car
#   make -C c_build MODEL=rtr_car SRC=/tmp/car OUT=/tmp/car/out && /tmp/car/out/example --x0 ...
# (codegen/CMakeLists.txt builds and installs the library for find_package/pkg-config users.)
MODEL   ?= rtr_unicycle
SRC     ?= ../codegen
OUT     ?= out
CC      ?= cc
STD     ?= -std=c99
# WERROR=-Werror turns warnings into errors (the test suite builds so; a consumer's newer compiler
# may warn where ours does not, so it is not the default)
WERROR  ?=
CFLAGS  ?= -O3 -Wall $(WERROR) -fno-math-errno -flto -fno-semantic-interposition
SANFLAGS = -O1 -g -fsanitize=address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer -Wall $(WERROR)
# the example's model (its default is the committed rtr_unicycle build)
UPPER   := $(shell echo $(MODEL) | tr a-z A-Z)
EXAMPLE_DEFS = -DMM_MODEL=$(MODEL) -DMM_UPPER=$(UPPER) -DMM_HEADER='"$(MODEL)_api.h"' \
               $(if $(filter rtr_unicycle,$(MODEL)),-DMM_PAPER_X0=1,)
SOURCES  = $(SRC)/$(MODEL).c $(SRC)/$(MODEL)_api.c $(SRC)/mm_runtime.c
HEADERS  = $(SRC)/$(MODEL).h $(SRC)/$(MODEL)_api.h $(SRC)/mm_runtime.h

.PHONY: all run sanitize clean

all: $(OUT)/lib$(MODEL).so $(OUT)/example

$(OUT):
	mkdir -p $(OUT)

$(OUT)/lib$(MODEL).so: $(SOURCES) $(HEADERS) | $(OUT)
	$(CC) $(STD) $(CFLAGS) -fPIC -shared -o $@ $(SOURCES) -lm

# the one plain-C example, for any build
EXAMPLE = $(CURDIR)/../codegen/example_main.c

$(OUT)/example: $(EXAMPLE) $(SOURCES) $(HEADERS) | $(OUT)
	$(CC) $(STD) $(CFLAGS) $(EXAMPLE_DEFS) -I$(SRC) -o $@ $(EXAMPLE) $(SOURCES) -lm

$(OUT)/example_sanitized: $(EXAMPLE) $(SOURCES) $(HEADERS) | $(OUT)
	$(CC) $(STD) $(SANFLAGS) $(EXAMPLE_DEFS) -I$(SRC) -o $@ $(EXAMPLE) $(SOURCES) -lm

run: $(OUT)/example
	$(OUT)/example

sanitize: $(OUT)/example_sanitized
	$(OUT)/example_sanitized

clean:
	rm -rf $(OUT)
