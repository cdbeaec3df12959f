# Tests of studio/.
