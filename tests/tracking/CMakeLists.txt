# Tests of tracking/.
