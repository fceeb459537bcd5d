# Numerical robustness: clouds far from the origin give the results of the same cloud at the origin.
pss_add_test(test_large_coordinates test_large_coordinates.cpp LIBS pss::io)
