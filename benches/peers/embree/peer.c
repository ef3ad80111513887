/* Embree 3 peer for Kinescope's ray passes: loads a folder written by
 * `kinescope bench --dump DIR` (format in README.md beside this file), builds Embree's
 * BVH over the same world-space triangles with its default quality, traces the same
 * rays one at a time (camera, bounce, shadow) and the camera and shadow rays in
 * packets of 8 on one thread, checks its hits against Kinescope's, and prints Mrays/s.
 *
 *   cc -O3 -march=x86-64 -o peer peer.c -lembree3 && ./peer DIR/one-mesh
 */
#include <embree3/rtcore.h>
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

/* Rounds per pass (the fastest counts); 1, as `kinescope bench` times its passes once. */
#ifndef ROUNDS
#define ROUNDS 1
#endif

/* Embree 3's C API names its structs without typedefs. */
typedef struct RTCRayHit RTCRayHit;
typedef struct RTCRayHit8 RTCRayHit8;
typedef struct RTCIntersectContext RTCIntersectContext;

typedef struct {
    float o[3], d[3], tmax, time;
} Ray;

static double now(void) {
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return ts.tv_sec + ts.tv_nsec * 1e-9;
}

/* The whole file, and its size in bytes; exits on failure. */
static void *slurp(const char *dir, const char *name, size_t *size) {
    char path[4096];
    snprintf(path, sizeof path, "%s/%s", dir, name);
    FILE *f = fopen(path, "rb");
    if (!f) {
        fprintf(stderr, "error: %s: cannot open\n", path);
        exit(1);
    }
    fseek(f, 0, SEEK_END);
    long n = ftell(f);
    fseek(f, 0, SEEK_SET);
    void *buf = malloc(n > 0 ? (size_t)n : 1);
    if (!buf || fread(buf, 1, (size_t)n, f) != (size_t)n) {
        fprintf(stderr, "error: %s: cannot read\n", path);
        exit(1);
    }
    fclose(f);
    *size = (size_t)n;
    return buf;
}

/* Builds with all threads, of which the best and worst are printed. */
#define BUILDS 5

static RTCScene build(RTCDevice dev, const float *tris, size_t n, double *secs) {
    RTCScene scene = rtcNewScene(dev);
    RTCGeometry g = rtcNewGeometry(dev, RTC_GEOMETRY_TYPE_TRIANGLE);
    float *v = rtcSetNewGeometryBuffer(g, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3,
                                       3 * sizeof(float), 3 * n);
    unsigned *idx = rtcSetNewGeometryBuffer(g, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3,
                                            3 * sizeof(unsigned), n);
    memcpy(v, tris, n * 9 * sizeof(float));
    for (size_t i = 0; i < 3 * n; i++) idx[i] = (unsigned)i;
    rtcCommitGeometry(g);
    rtcAttachGeometry(scene, g);
    rtcReleaseGeometry(g);
    double t0 = now();
    rtcCommitScene(scene);
    *secs = now() - t0;
    return scene;
}

static void setup(RTCRayHit *rh, const Ray *r) {
    rh->ray.org_x = r->o[0];
    rh->ray.org_y = r->o[1];
    rh->ray.org_z = r->o[2];
    rh->ray.dir_x = r->d[0];
    rh->ray.dir_y = r->d[1];
    rh->ray.dir_z = r->d[2];
    rh->ray.tnear = 0.0f;
    rh->ray.tfar = r->tmax;
    rh->ray.time = 0.0f;
    rh->ray.mask = 0xffffffffu;
    rh->ray.id = 0;
    rh->ray.flags = 0;
    rh->hit.geomID = RTC_INVALID_GEOMETRY_ID;
    rh->hit.primID = RTC_INVALID_GEOMETRY_ID;
    rh->hit.instID[0] = RTC_INVALID_GEOMETRY_ID;
}

/* Lane j of an 8-ray packet from a dumped ray. */
static void setup8(struct RTCRay8 *p, int j, const Ray *r) {
    p->org_x[j] = r->o[0];
    p->org_y[j] = r->o[1];
    p->org_z[j] = r->o[2];
    p->dir_x[j] = r->d[0];
    p->dir_y[j] = r->d[1];
    p->dir_z[j] = r->d[2];
    p->tnear[j] = 0.0f;
    p->tfar[j] = r->tmax;
    p->time[j] = 0.0f;
    p->mask[j] = 0xffffffffu;
    p->id[j] = 0;
    p->flags[j] = 0;
}

/* Agreement of nearest hits: the same triangle at the same distance; a different
 * triangle at the same distance (a ray through a shared edge or vertex); or a real
 * disagreement (one hits, the other misses, or the distances differ). */
typedef struct {
    size_t same, edge, differ;
} Agree;

static void compare(Agree *a, float t, unsigned prim, const float *kt, const uint32_t *kp) {
    int hit = prim != RTC_INVALID_GEOMETRY_ID, khit = *kp != UINT32_MAX;
    if (!hit && !khit) {
        a->same++;
    } else if (hit && khit && fabsf(t - *kt) <= 1e-4f * fmaxf(1.0f, *kt)) {
        if (prim == *kp) a->same++;
        else a->edge++;
    } else {
        a->differ++;
    }
}

static void report(const char *scene, const char *kind, size_t n, double secs, Agree *a) {
    printf("%-12s %-10s %9zu rays %8.2f Mrays/s", scene, kind, n, n / secs / 1e6);
    if (a)
        printf("   same %.4f %%, shared edge %.4f %%, differ %.4f %%", 100.0 * a->same / n,
               100.0 * a->edge / n, 100.0 * a->differ / n);
    printf("\n");
}

int main(int argc, char **argv) {
    if (argc != 2) {
        fprintf(stderr, "usage: %s DIR (a folder written by kinescope bench --dump)\n", argv[0]);
        return 2;
    }
    const char *dir = argv[1];
    const char *scene_name = strrchr(dir, '/') ? strrchr(dir, '/') + 1 : dir;
    size_t bytes;
    float *tris = slurp(dir, "triangles.bin", &bytes);
    size_t n = bytes / 36;

    /* Build with Embree's own threads (its default) five times, the first of which
       also starts its thread pool, then again on one thread. */
    double build_one, build_best = 1e30, build_worst = 0;
    RTCDevice all = rtcNewDevice(NULL);
    for (int k = 0; k < BUILDS; k++) {
        double secs;
        RTCScene s_all = build(all, tris, n, &secs);
        rtcReleaseScene(s_all);
        build_best = secs < build_best ? secs : build_best;
        build_worst = secs > build_worst ? secs : build_worst;
    }
    /* Embree sizes its task scheduler by the most threads any live device asks for:
       while `all` lives, a device of one thread would build on all of them. */
    rtcReleaseDevice(all);
    RTCDevice dev = rtcNewDevice("threads=1");
    RTCScene scene = build(dev, tris, n, &build_one);
    printf("%-12s build      %9zu tris  %.3f-%.3f s (all threads, %d builds), %.3f s (one "
           "thread)\n",
           scene_name, n, build_best, build_worst, BUILDS, build_one);

    RTCIntersectContext ctx;
    int status = 0;
    const char *closest[2] = {"camera", "bounce"};
    for (int k = 0; k < 2; k++) {
        char rn[64], hn[64];
        snprintf(rn, sizeof rn, "%s.rays", closest[k]);
        snprintf(hn, sizeof hn, "%s.hits", closest[k]);
        size_t rb, hb;
        Ray *rays = slurp(dir, rn, &rb);
        unsigned char *hits = slurp(dir, hn, &hb);
        size_t m = rb / sizeof(Ray);
        float *t = malloc(m * sizeof(float));
        unsigned *prim = malloc(m * sizeof(unsigned));
        double best = INFINITY;
        for (int round = 0; round < ROUNDS; round++) {
            double t0 = now();
            for (size_t i = 0; i < m; i++) {
                RTCRayHit rh;
                setup(&rh, &rays[i]);
                rtcInitIntersectContext(&ctx);
                rtcIntersect1(scene, &ctx, &rh);
                t[i] = rh.ray.tfar;
                prim[i] = rh.hit.geomID == RTC_INVALID_GEOMETRY_ID ? RTC_INVALID_GEOMETRY_ID
                                                                   : rh.hit.primID;
            }
            double dt = now() - t0;
            if (dt < best) best = dt;
        }
        Agree a = {0};
        for (size_t i = 0; i < m; i++) {
            float kt;
            uint32_t kp;
            memcpy(&kt, hits + 8 * i, 4);
            memcpy(&kp, hits + 8 * i + 4, 4);
            compare(&a, t[i], prim[i], &kt, &kp);
        }
        report(scene_name, closest[k], m, best, &a);
        if (a.differ * 1000 > m) status = 1;

        if (k == 0) {
            /* Camera rays in packets of 8 consecutive rays. */
            size_t p = m / 8 * 8;
            Agree pa = {0};
            double pbest = INFINITY;
            for (int round = 0; round < ROUNDS; round++) {
                double t0 = now();
                for (size_t i = 0; i < p; i += 8) {
                    RTCRayHit8 rh;
                    RTC_ALIGN(32) int valid[8];
                    for (int j = 0; j < 8; j++) {
                        valid[j] = -1;
                        setup8(&rh.ray, j, &rays[i + j]);
                        rh.hit.geomID[j] = RTC_INVALID_GEOMETRY_ID;
                        rh.hit.primID[j] = RTC_INVALID_GEOMETRY_ID;
                        rh.hit.instID[0][j] = RTC_INVALID_GEOMETRY_ID;
                    }
                    rtcInitIntersectContext(&ctx);
                    ctx.flags = RTC_INTERSECT_CONTEXT_FLAG_COHERENT;
                    rtcIntersect8(valid, scene, &ctx, &rh);
                    for (int j = 0; j < 8; j++) {
                        t[i + j] = rh.ray.tfar[j];
                        prim[i + j] = rh.hit.geomID[j] == RTC_INVALID_GEOMETRY_ID
                                          ? RTC_INVALID_GEOMETRY_ID
                                          : rh.hit.primID[j];
                    }
                }
                double dt = now() - t0;
                if (dt < pbest) pbest = dt;
            }
            for (size_t i = 0; i < p; i++) {
                float kt;
                uint32_t kp;
                memcpy(&kt, hits + 8 * i, 4);
                memcpy(&kp, hits + 8 * i + 4, 4);
                compare(&pa, t[i], prim[i], &kt, &kp);
            }
            report(scene_name, "camera x8", p, pbest, &pa);
            if (pa.differ * 1000 > p) status = 1;
        }
        free(t);
        free(prim);
        free(rays);
        free(hits);
    }

    /* Shadow rays: any hit. */
    size_t rb, hb;
    Ray *rays = slurp(dir, "shadow.rays", &rb);
    uint32_t *occl = slurp(dir, "shadow.hits", &hb);
    size_t m = rb / sizeof(Ray);
    unsigned char *blocked = malloc(m ? m : 1);
    double best = INFINITY;
    for (int round = 0; round < ROUNDS; round++) {
        double t0 = now();
        for (size_t i = 0; i < m; i++) {
            RTCRayHit rh;
            setup(&rh, &rays[i]);
            rtcInitIntersectContext(&ctx);
            rtcOccluded1(scene, &ctx, &rh.ray);
            blocked[i] = rh.ray.tfar == -INFINITY;
        }
        double dt = now() - t0;
        if (dt < best) best = dt;
    }
    Agree a = {0};
    for (size_t i = 0; i < m; i++) {
        if (blocked[i] == (occl[i] != 0)) a.same++;
        else a.differ++;
    }
    report(scene_name, "shadow", m, best, &a);
    if (a.differ * 1000 > m) status = 1;

    /* Shadow rays in packets of 8 consecutive rays (those of neighbouring hits). */
    size_t p = m / 8 * 8;
    double pbest = INFINITY;
    for (int round = 0; round < ROUNDS; round++) {
        double t0 = now();
        for (size_t i = 0; i < p; i += 8) {
            struct RTCRay8 r8;
            RTC_ALIGN(32) int valid[8];
            for (int j = 0; j < 8; j++) {
                valid[j] = -1;
                setup8(&r8, j, &rays[i + j]);
            }
            rtcInitIntersectContext(&ctx);
            ctx.flags = RTC_INTERSECT_CONTEXT_FLAG_COHERENT;
            rtcOccluded8(valid, scene, &ctx, &r8);
            for (int j = 0; j < 8; j++) blocked[i + j] = r8.tfar[j] == -INFINITY;
        }
        double dt = now() - t0;
        if (dt < pbest) pbest = dt;
    }
    Agree pa = {0};
    for (size_t i = 0; i < p; i++) {
        if (blocked[i] == (occl[i] != 0)) pa.same++;
        else pa.differ++;
    }
    report(scene_name, "shadow x8", p, pbest, &pa);
    if (pa.differ * 1000 > p) status = 1;
    if (status) fprintf(stderr, "error: more than 0.1 %% of the hits differ from Kinescope's\n");
    rtcReleaseScene(scene);
    rtcReleaseDevice(dev);
    free(tris);
    free(blocked);
    free(occl);
    free(rays);
    return status;
}
