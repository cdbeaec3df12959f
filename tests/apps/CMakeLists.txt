# Tests of apps/.
