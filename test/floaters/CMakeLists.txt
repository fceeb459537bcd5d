# Unit tests of modules/floaters.
pss_add_test(test_floaters test_floaters.cpp LIBS pss::floaters pss::surface pss::io)
