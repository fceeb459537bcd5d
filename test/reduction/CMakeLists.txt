# Unit tests of modules/reduction (and the surface built from its proxies).
pss_add_test(test_variational_reduction test_variational_reduction.cpp LIBS pss::reduction pss::surface pss::io)
