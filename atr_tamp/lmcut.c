/* The compiled core of atr_tamp.heuristics: h_max and LM-cut over a relaxed task.
 *
 * It computes exactly what the Python implementation in heuristics.py computes (the same
 * precondition choice, the same cut, the same order of updates), on the relaxed task that
 * RelaxedTask builds: facts and operators as integers, preconditions, adds, achievers and
 * the precondition-of lists as flat arrays, and each operator's copies (an operator with
 * conditional effects has one relaxed copy per effect; LM-cut lowers their shared cost at
 * once). Python loads it with ctypes (see heuristics.py); it allocates its work arrays
 * once per task, so an evaluation allocates nothing.
 */
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

typedef int64_t cost_t;
#define INF INT64_MAX

typedef struct {
    cost_t key;
    int64_t tie;
    int fact;
} entry_t;

typedef struct {
    int num_facts, num_ops, always, goal, goal_op, split;
    int *pre_start, *pre, *add_start, *add, *pre_of_start, *pre_of, *ach_start, *ach;
    int *copy_start, *copy, *origin, *num_pre;
    cost_t *base_cost;
    /* work arrays */
    cost_t *fact_cost, *cost, *supporter_cost;
    int *unsatisfied, *supporter, *zone_facts, *stack, *cut, *expanded;
    char *zone, *in_cut;
    entry_t *heap;
    int heap_size, heap_capacity;
} task_t;

static int *copy_ints(const int *from, int n) {
    int *to = malloc(sizeof(int) * (n > 0 ? n : 1));
    if (n > 0) memcpy(to, from, sizeof(int) * n);
    return to;
}

static int less(const entry_t *a, const entry_t *b) {
    return a->key < b->key || (a->key == b->key && a->tie < b->tie);
}

static void push(task_t *t, cost_t key, int64_t tie, int fact) {
    if (t->heap_size == t->heap_capacity) {
        t->heap_capacity *= 2;
        t->heap = realloc(t->heap, sizeof(entry_t) * t->heap_capacity);
    }
    int i = t->heap_size++;
    entry_t e = {key, tie, fact};
    while (i > 0) {
        int parent = (i - 1) / 2;
        if (!less(&e, &t->heap[parent])) break;
        t->heap[i] = t->heap[parent];
        i = parent;
    }
    t->heap[i] = e;
}

static entry_t pop(task_t *t) {
    entry_t top = t->heap[0];
    entry_t last = t->heap[--t->heap_size];
    int i = 0, n = t->heap_size;
    for (;;) {
        int child = 2 * i + 1;
        if (child >= n) break;
        if (child + 1 < n && less(&t->heap[child + 1], &t->heap[child])) child++;
        if (!less(&t->heap[child], &last)) break;
        t->heap[i] = t->heap[child];
        i = child;
    }
    if (n > 0) t->heap[i] = last;
    return top;
}

void *atr_task_new(int num_facts, int num_ops, int always, int goal, int goal_op, int split,
                   const int *pre_start, const int *pre, const int *add_start, const int *add,
                   const int *pre_of_start, const int *pre_of, const int *ach_start,
                   const int *ach, const int *copy_start, const int *copy, const int *origin,
                   int num_origins, const int64_t *base_cost) {
    task_t *t = calloc(1, sizeof(task_t));
    t->num_facts = num_facts; t->num_ops = num_ops; t->always = always; t->goal = goal;
    t->goal_op = goal_op; t->split = split;
    t->pre_start = copy_ints(pre_start, num_ops + 1);
    t->pre = copy_ints(pre, pre_start[num_ops]);
    t->add_start = copy_ints(add_start, num_ops + 1);
    t->add = copy_ints(add, add_start[num_ops]);
    t->pre_of_start = copy_ints(pre_of_start, num_facts + 1);
    t->pre_of = copy_ints(pre_of, pre_of_start[num_facts]);
    t->ach_start = copy_ints(ach_start, num_facts + 1);
    t->ach = copy_ints(ach, ach_start[num_facts]);
    t->copy_start = copy_ints(copy_start, num_origins + 1);
    t->copy = copy_ints(copy, copy_start[num_origins]);
    t->origin = copy_ints(origin, num_ops);
    t->num_pre = malloc(sizeof(int) * (num_ops > 0 ? num_ops : 1));
    for (int o = 0; o < num_ops; o++) t->num_pre[o] = pre_start[o + 1] - pre_start[o];
    t->base_cost = malloc(sizeof(cost_t) * (num_ops > 0 ? num_ops : 1));
    memcpy(t->base_cost, base_cost, sizeof(cost_t) * num_ops);
    t->fact_cost = malloc(sizeof(cost_t) * num_facts);
    t->cost = malloc(sizeof(cost_t) * (num_ops > 0 ? num_ops : 1));
    t->supporter_cost = malloc(sizeof(cost_t) * (num_ops > 0 ? num_ops : 1));
    t->unsatisfied = malloc(sizeof(int) * (num_ops > 0 ? num_ops : 1));
    t->supporter = malloc(sizeof(int) * (num_ops > 0 ? num_ops : 1));
    t->zone_facts = malloc(sizeof(int) * num_facts);
    t->stack = malloc(sizeof(int) * num_facts);
    t->cut = malloc(sizeof(int) * (num_ops > 0 ? num_ops : 1));
    t->expanded = malloc(sizeof(int) * (num_ops > 0 ? num_ops : 1));
    t->zone = calloc(num_facts, 1);
    t->in_cut = calloc(num_ops > 0 ? num_ops : 1, 1);
    t->heap_capacity = 64;
    t->heap = malloc(sizeof(entry_t) * t->heap_capacity);
    return t;
}

void atr_task_free(void *handle) {
    task_t *t = handle;
    if (!t) return;
    free(t->pre_start); free(t->pre); free(t->add_start); free(t->add);
    free(t->pre_of_start); free(t->pre_of); free(t->ach_start); free(t->ach);
    free(t->copy_start); free(t->copy); free(t->origin); free(t->num_pre);
    free(t->base_cost); free(t->fact_cost); free(t->cost); free(t->supporter_cost);
    free(t->unsatisfied); free(t->supporter); free(t->zone_facts); free(t->stack);
    free(t->cut); free(t->expanded); free(t->zone); free(t->in_cut); free(t->heap);
    free(t);
}

/* h_max of every fact from the state (a little-endian bitset of the task's facts) under
 * the costs in t->cost, with each operator's supporter: heap order (cost, insertion). */
static void hmax(task_t *t, const unsigned char *state, int num_bytes) {
    int64_t seq = 0;
    for (int f = 0; f < t->num_facts; f++) t->fact_cost[f] = INF;
    memcpy(t->unsatisfied, t->num_pre, sizeof(int) * t->num_ops);
    for (int o = 0; o < t->num_ops; o++) { t->supporter[o] = -1; t->supporter_cost[o] = INF; }
    t->heap_size = 0;
    for (int byte = 0; byte < num_bytes; byte++) {
        for (int bit = 0; bit < 8 && state[byte]; bit++) {
            if (state[byte] >> bit & 1) {
                int f = byte * 8 + bit;
                if (f < t->always) { t->fact_cost[f] = 0; push(t, 0, seq++, f); }
            }
        }
    }
    t->fact_cost[t->always] = 0;
    push(t, 0, seq++, t->always);
    while (t->heap_size) {
        entry_t e = pop(t);
        int f = e.fact;
        cost_t c = e.key;
        if (t->fact_cost[f] != c) continue;
        for (int i = t->pre_of_start[f]; i < t->pre_of_start[f + 1]; i++) {
            int o = t->pre_of[i];
            if (--t->unsatisfied[o] == 0) {
                t->supporter[o] = f;
                t->supporter_cost[o] = c;
                cost_t reached = c + t->cost[o];
                for (int j = t->add_start[o]; j < t->add_start[o + 1]; j++) {
                    int g = t->add[j];
                    if (reached < t->fact_cost[g]) {
                        t->fact_cost[g] = reached;
                        push(t, reached, seq++, g);
                    }
                }
            }
        }
    }
}

int64_t atr_hmax(void *handle, const unsigned char *state, int num_bytes) {
    task_t *t = handle;
    memcpy(t->cost, t->base_cost, sizeof(cost_t) * t->num_ops);
    hmax(t, state, num_bytes);
    return t->fact_cost[t->goal] == INF ? -1 : t->fact_cost[t->goal];
}

/* Lower the costs of the cut by `landmark` and propagate the decrease through h_max. */
static void lower(task_t *t, int num_cut, cost_t landmark) {
    t->heap_size = 0;
    for (int k = 0; k < num_cut; k++) {
        int o = t->cut[k];
        t->cost[o] -= landmark;
        if (t->supporter[o] < 0) continue;
        cost_t reached = t->supporter_cost[o] + t->cost[o];
        for (int j = t->add_start[o]; j < t->add_start[o + 1]; j++) {
            int g = t->add[j];
            if (reached < t->fact_cost[g]) { t->fact_cost[g] = reached; push(t, reached, g, g); }
        }
    }
    while (t->heap_size) {
        entry_t e = pop(t);
        int f = e.fact;
        cost_t c = e.key;
        if (c > t->fact_cost[f]) continue;
        for (int i = t->pre_of_start[f]; i < t->pre_of_start[f + 1]; i++) {
            int o = t->pre_of[i];
            if (t->supporter[o] != f || t->supporter_cost[o] <= c) continue;
            cost_t old = t->supporter_cost[o];
            int best = f;
            cost_t best_cost = c;
            for (int j = t->pre_start[o]; j < t->pre_start[o + 1]; j++) {
                int p = t->pre[j];
                if (t->fact_cost[p] > best_cost) { best = p; best_cost = t->fact_cost[p]; }
            }
            t->supporter[o] = best;
            t->supporter_cost[o] = best_cost;
            if (best_cost != old) {
                cost_t reached = best_cost + t->cost[o];
                for (int j = t->add_start[o]; j < t->add_start[o + 1]; j++) {
                    int g = t->add[j];
                    if (reached < t->fact_cost[g]) {
                        t->fact_cost[g] = reached;
                        push(t, reached, g, g);
                    }
                }
            }
        }
    }
}

/* The goal zone (facts that reach the goal by zero-cost justification edges) and the cut:
 * reached operators that enter it from outside. Returns the cut's size. */
static int cut(task_t *t) {
    int num_zone = 0, top = 0, num_cut = 0;
    memset(t->zone, 0, t->num_facts);
    t->zone[t->goal] = 1;
    t->zone_facts[num_zone++] = t->goal;
    t->stack[top++] = t->goal;
    while (top) {
        int f = t->stack[--top];
        for (int i = t->ach_start[f]; i < t->ach_start[f + 1]; i++) {
            int o = t->ach[i], p = t->supporter[o];
            if (p >= 0 && t->cost[o] == 0 && !t->zone[p]) {
                t->zone[p] = 1;
                t->zone_facts[num_zone++] = p;
                t->stack[top++] = p;
            }
        }
    }
    for (int k = 0; k < num_zone; k++) {
        int f = t->zone_facts[k];
        for (int i = t->ach_start[f]; i < t->ach_start[f + 1]; i++) {
            int o = t->ach[i], p = t->supporter[o];
            if (p >= 0 && !t->zone[p] && !t->in_cut[o]) {
                t->in_cut[o] = 1;
                t->cut[num_cut++] = o;
            }
        }
    }
    return num_cut;
}

int64_t atr_lmcut(void *handle, const unsigned char *state, int num_bytes) {
    task_t *t = handle;
    memcpy(t->cost, t->base_cost, sizeof(cost_t) * t->num_ops);
    hmax(t, state, num_bytes);
    if (t->fact_cost[t->goal] == INF) return -1;
    int64_t total = 0;
    while (t->fact_cost[t->goal] != 0) {
        int num_cut = cut(t);
        if (num_cut == 0) break;
        cost_t landmark = INF;
        for (int k = 0; k < num_cut; k++)
            if (t->cost[t->cut[k]] < landmark) landmark = t->cost[t->cut[k]];
        total += landmark;
        if (t->split) {
            /* The copies of an operator share its cost: lower it in all of them once. */
            int n = 0;
            for (int k = 0; k < num_cut; k++) t->in_cut[t->cut[k]] = 0;
            for (int k = 0; k < num_cut; k++) {
                int origin = t->origin[t->cut[k]];
                for (int i = t->copy_start[origin]; i < t->copy_start[origin + 1]; i++) {
                    int c = t->copy[i];
                    if (!t->in_cut[c]) { t->in_cut[c] = 1; t->expanded[n++] = c; }
                }
            }
            memcpy(t->cut, t->expanded, sizeof(int) * n);
            num_cut = n;
        }
        lower(t, num_cut, landmark);
        for (int k = 0; k < num_cut; k++) t->in_cut[t->cut[k]] = 0;
    }
    return total;
}
