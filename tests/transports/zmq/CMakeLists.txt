anim_add_test(test_zmq_transport SANITIZE SOURCES test_zmq.cpp LIBS anim::zmq)
