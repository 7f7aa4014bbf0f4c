#!/usr/bin/env python3
"""Per-frame comparison of two runs of the same sequence (e.g. without / with --online).

    python3 tools/compare_runs.py GT.txt A.txt B.txt A_stats.csv B_stats.csv FIRST LAST

For frames FIRST..LAST prints, for run A and run B, the survivors (n_loop2), the status, B's
params_version and the consecutive-frame error against the ground truth (translation mm,
rotation deg); '<<' marks frames where B is worse by > 5 mm, '>>' where A is. Trajectories in TUM
format, stats as written by `rgbdvo run --stats` (comment lines skipped). No dependencies.
"""
import sys, math, csv
def rd(p):
    out=[]
    for l in open(p):
        if l.startswith('#') or not l.strip(): continue
        v=list(map(float,l.split())); out.append(v)
    return out
def qm(a,b):
    ax,ay,az,aw=a; bx,by,bz,bw=b
    return (aw*bx+ax*bw+ay*bz-az*by, aw*by-ax*bz+ay*bw+az*bx, aw*bz+ax*by-ay*bx+az*bw, aw*bw-ax*bx-ay*by-az*bz)
def qc(q): return (-q[0],-q[1],-q[2],q[3])
def qr(q,v):
    p=qm(qm(q,(v[0],v[1],v[2],0)),qc(q)); return p[:3]
def inv(T):
    t,q=T; qi=qc(q); ti=qr(qi,t); return ((-ti[0],-ti[1],-ti[2]),qi)
def mul(A,B):
    ta,qa=A; tb,qb=B; r=qr(qa,tb); return ((ta[0]+r[0],ta[1]+r[1],ta[2]+r[2]), qm(qa,qb))
def T(v): return ((v[1],v[2],v[3]),(v[4],v[5],v[6],v[7]))
gt=rd(sys.argv[1])
def near(t):
    b=min(gt,key=lambda g:abs(g[0]-t)); return T(b)
def rel(traj):
    res=[]
    for i in range(1,len(traj)):
        Ge=mul(inv(near(traj[i-1][0])),near(traj[i][0])); Ee=mul(inv(T(traj[i-1])),T(traj[i]))
        E=mul(inv(Ge),Ee); t=math.sqrt(sum(x*x for x in E[0])); ang=2*math.degrees(math.acos(min(1,abs(E[1][3]))))
        res.append((t,ang))
    return res
a=rd(sys.argv[2]); b=rd(sys.argv[3])
sa=list(csv.DictReader(l for l in open(sys.argv[4]) if not l.startswith('#'))); sb=list(csv.DictReader(l for l in open(sys.argv[5]) if not l.startswith('#')))
ra=rel(a); rb=rel(b)
lo,hi=int(sys.argv[6]),int(sys.argv[7])
ca=cb=0
for i in range(len(ra)):
    ca+=ra[i][0]**2; cb+=rb[i][0]**2
    if lo<=i+1<=hi:
        print("%3d A %4s %3s err %6.1fmm %5.2fdeg | B %4s %3s v%s err %6.1fmm %5.2fdeg  %s"%(i+1,sa[i+1]['n_loop2'],sa[i+1]['status'][:4],1000*ra[i][0],ra[i][1],sb[i+1]['n_loop2'],sb[i+1]['status'][:4],sb[i+1]['params_version'],1000*rb[i][0],rb[i][1], '<<' if rb[i][0]>ra[i][0]+0.005 else ('>>' if ra[i][0]>rb[i][0]+0.005 else '')))
print("sum of squared translation errors A %.4f B %.4f"%(ca,cb))
