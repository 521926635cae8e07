#!/usr/bin/env python3
# How much PyTorch3D's per-pixel face limit (faces_per_pixel=50, the reference's renderer
# setting) would change the soft silhouette hoifit computes (which keeps every face within
# the blur radius): for each processed CAD model given, the model is turned (yaw 0.5, pitch
# 0.3 rad), scaled so that its box spans FILL of a SIZE x SIZE mask, and every pixel's
# S = 1 - prod(1 - sigmoid(-d/sigma)) is computed over all faces within the blur radius and
# over the 50 nearest in depth (a face's depth at a pixel: its z at its point nearest the
# pixel, as clipped barycentrics give). Prints per model the pixels covered, those with more
# than 50 faces, the largest |S_all - S_50| and the mean (S_all - S_50)^2 over the mask.
# Pure Python (no packages), a few minutes per model at 128 px. A measurement for README's
# renderer section, not part of the suite.
#
# usage: scripts/faces-per-pixel.py SIZE SIGMA FILL CAD_ROOT/<category>/<id> ...
#   e.g. scripts/faces-per-pixel.py 128 1e-4 0.6 bench/data/cad/laptop/2003
import sys, math, glob, os
def load(folder):
    V=[];F=[]
    for obj in sorted(glob.glob(folder+'/final/*.obj')):
        base=len(V)
        for line in open(obj):
            p=line.split()
            if not p: continue
            if p[0]=='v': V.append(tuple(map(float,p[1:4])))
            elif p[0]=='f': F.append(tuple(base+int(x.split('/')[0])-1 for x in p[1:4]))
    return V,F
def run(V,F,size,yaw,pitch,fill,sigma,K=50):
    cy,sy=math.cos(yaw),math.sin(yaw); cp,sp=math.cos(pitch),math.sin(pitch)
    R=[]
    for x,y,z in V:
        x,z = cy*x+sy*z, -sy*x+cy*z
        y,z = cp*y-sp*z, sp*y+cp*z
        R.append((x,y,z))
    xs=[r[0] for r in R]; ys=[r[1] for r in R]
    ext=max(max(xs)-min(xs),max(ys)-min(ys)); cx=(max(xs)+min(xs))/2; cyy=(max(ys)+min(ys))/2
    s=fill*size/ext
    P=[((x-cx)*s+size/2,(y-cyy)*s+size/2,z) for x,y,z in R]
    half=size/2; blur2=sigma*math.log(1/1e-4-1); rad2=blur2*half*half
    lists={}
    def closest(px,py,ax,ay,az,bx,by,bz):
        dx,dy=bx-ax,by-ay; l=dx*dx+dy*dy
        t=0 if l==0 else max(0,min(1,((px-ax)*dx+(py-ay)*dy)/l))
        ex,ey=ax+t*dx-px,ay+t*dy-py; return ex*ex+ey*ey, az+t*(bz-az)
    for a,b,c in F:
        (ax,ay,az),(bx,by,bz),(qx,qy,qz)=P[a],P[b],P[c]
        r=math.sqrt(rad2)
        x0=max(0,int(math.floor(min(ax,bx,qx)-r))); x1=min(size-1,int(math.ceil(max(ax,bx,qx)+r)))
        y0=max(0,int(math.floor(min(ay,by,qy)-r))); y1=min(size-1,int(math.ceil(max(ay,by,qy)+r)))
        area=(bx-ax)*(qy-ay)-(by-ay)*(qx-ax)
        for y in range(y0,y1+1):
            py=y+0.5
            for x in range(x0,x1+1):
                px=x+0.5
                w0=(qx-bx)*(py-by)-(qy-by)*(px-bx); w1=(ax-qx)*(py-qy)-(ay-qy)*(px-qx); w2=(bx-ax)*(py-ay)-(by-ay)*(px-ax)
                e=[closest(px,py,ax,ay,az,bx,by,bz),closest(px,py,bx,by,bz,qx,qy,qz),closest(px,py,qx,qy,qz,ax,ay,az)]
                d2,z=min(e)
                inside = area!=0 and ((w0>=0 and w1>=0 and w2>=0) or (w0<=0 and w1<=0 and w2<=0))
                if inside:
                    z=(w0*az+w1*bz+w2*qz)/area; d=-d2
                elif d2<=rad2: d=d2
                else: continue
                lists.setdefault(y*size+x,[]).append((z,d/(half*half)))
    maxdiff=0; sumdiff=0; over=0
    for k,l in lists.items():
        def S(faces):
            t=1.0
            for z,d in faces:
                t*=1-1/(1+math.exp(min(700,d/sigma)))
            return 1-t
        if len(l)<=K: continue
        over+=1
        l.sort()
        diff=abs(S(l)-S(l[:K]))
        maxdiff=max(maxdiff,diff); sumdiff+=diff*diff
    return len(lists),over,maxdiff,sumdiff/(size*size)
size=int(sys.argv[1]); sigma=float(sys.argv[2]); fill=float(sys.argv[3])
for folder in sys.argv[4:]:
    V,F=load(folder)
    n,over,mx,mse=run(V,F,size,0.5,0.3,fill,sigma)
    print(f"{os.path.basename(os.path.dirname(folder))}/{os.path.basename(folder)} size {size} sigma {sigma} fill {fill}: covered {n}, over 50 {over}, max |dS| {mx:.4f}, mean dS^2 over the mask {mse:.2e}", flush=True)
