# Tests of deform/.
