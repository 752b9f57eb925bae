anim_add_test(test_zmq_transport SANITIZE TSAN SOURCES test_zmq.cpp LIBS anim::zmq)
# CURVE keys, the bind rule and the ZAP allowlist (docs/protocol.md "Security").
anim_add_test(test_zmq_curve SANITIZE TSAN SOURCES test_curve.cpp LIBS anim::zmq)
