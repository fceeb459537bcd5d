pss_add_test(test_tiles test_tiles.cpp LIBS pss::tiles pss::io)
