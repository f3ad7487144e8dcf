/* Anchor of the pom_idl library; the generated pom.c is added by idlc_generate. */
#include "pom.h"
