/*
 * test_can_support.h — helpers shared by the CAN link and codec tests.
 */
#ifndef RINS_TEST_CAN_SUPPORT_H
#define RINS_TEST_CAN_SUPPORT_H

#include "test_support.h"

#include "rins_can.h"

/** Fails unless two frames agree in every field and their payload. */
static inline void assert_frame_equal(const rins_can_frame_t *actual, const rins_can_frame_t *expected)
{
    assert_int_equal(actual->id, expected->id);
    assert_int_equal(actual->extended, expected->extended);
    assert_int_equal(actual->fd, expected->fd);
    assert_int_equal(actual->brs, expected->brs);
    assert_int_equal(actual->len, expected->len);
    assert_memory_equal(actual->data, expected->data, expected->len);
}

#endif /* RINS_TEST_CAN_SUPPORT_H */
