#!/usr/bin/env python3
"""The baked glTF, as a viewer sees it, against a reference at surface sensors.

    python3 benches/baked_at_sensors.py POINTS REFERENCE.csv BAKED.glb [BAKED2.glb ...]

For each sensor of POINTS (`x y z dx dy dz` a line, on a surface, facing out of it) the
script finds the baked triangle the point lies on (facing the sensor's way, within 0.5 m),
interpolates its vertices' `_ILLUMINANCE` (lux, mean of the channels) barycentrically, and
compares with REFERENCE (one value a line after a header, e.g.
benches/reference/office_surface_mitsuba.csv from Mitsuba 3): RMS, bias, P95 and max of the
relative error with a floor of a tenth of the mean, as benches/surface.rs does for the
sensors' own readings. Those readings gather at the point; this reads what the bake
exported, interpolation and all. Needs numpy (PyPI). The baked file must be a .glb written by
`lambert bake` (world-space positions, `_ILLUMINANCE` per vertex).
"""
import json, struct, sys
import numpy as np
def read(path):
    b=open(path,'rb').read()
    n=struct.unpack_from('<I',b,12)[0]
    j=json.loads(b[20:20+n]); off=20+n
    blen=struct.unpack_from('<I',b,off)[0]; bin_=b[off+8:off+8+blen]
    P=[];E=[];I=[];base=0
    def acc(i, dt=np.float32):
        a=j['accessors'][i]; bv=j['bufferViews'][a['bufferView']]
        comp={'SCALAR':1,'VEC2':2,'VEC3':3,'VEC4':4}[a['type']]
        ct={5126:np.float32,5125:np.uint32,5123:np.uint16}[a['componentType']]
        o=bv.get('byteOffset',0)+a.get('byteOffset',0)
        return np.frombuffer(bin_,dtype=ct,count=a['count']*comp,offset=o).reshape(-1,comp)
    # Lambert writes world-space positions with identity node transforms.
    for m in j['meshes']:
        for p in m['primitives']:
            pos=acc(p['attributes']['POSITION']).astype(np.float64)
            ill=acc(p['attributes']['_ILLUMINANCE']).astype(np.float64)
            ill=ill.mean(axis=1) if ill.shape[1]>1 else ill[:,0]
            idx=acc(p['indices']).astype(np.int64).reshape(-1,3)
            P.append(pos);E.append(ill);I.append(idx+base);base+=len(pos)
    return np.concatenate(P),np.concatenate(E),np.concatenate(I)
def sensors(path):
    out=[]
    for l in open(path):
        l=l.strip()
        if not l or l.startswith('#'): continue
        out.append([float(x) for x in l.split()])
    return np.array(out)
def ref(path):
    lines=[l.strip() for l in open(path) if l.strip() and not l.startswith('#')]
    return np.array([float(x) for x in lines[1:]])
pts=sensors(sys.argv[1]); R=ref(sys.argv[2])
for g in sys.argv[3:]:
    P,E,I=read(g)
    A,B,C=P[I[:,0]],P[I[:,1]],P[I[:,2]]
    N=np.cross(B-A,C-A); area2=np.linalg.norm(N,axis=1); Nn=N/np.maximum(area2,1e-30)[:,None]
    cen=(A+B+C)/3
    vals=[]
    for s in pts:
        x=s[:3]; d=s[3:6]/np.linalg.norm(s[3:6])
        cand=np.where((np.linalg.norm(cen-x,axis=1)<0.5)&(Nn@d>0.9))[0]
        best=None;bd=1e9
        for t in cand:
            a,b,c=A[t],B[t],C[t]
            n=Nn[t]; dist=abs((x-a)@n)
            q=x-((x-a)@n)*n
            v0,v1,v2=b-a,c-a,q-a
            d00,d01,d11=v0@v0,v0@v1,v1@v1; d20,d21=v2@v0,v2@v1
            den=d00*d11-d01*d01
            if den<=0: continue
            v=(d11*d20-d01*d21)/den; w=(d00*d21-d01*d20)/den; u=1-v-w
            out=max(0,-u)+max(0,-v)+max(0,-w)
            score=dist+out*np.sqrt(area2[t])
            if score<bd:
                bd=score; uu,vv,ww=max(u,0),max(v,0),max(w,0); ssum=uu+vv+ww
                best=(uu*E[I[t,0]]+vv*E[I[t,1]]+ww*E[I[t,2]])/ssum
        vals.append(best if best is not None else np.nan)
    vals=np.array(vals); m=R.mean(); ok=~np.isnan(vals)
    e=(vals[ok]-R[ok])/np.maximum(R[ok],0.1*m)
    print(g, 'found',ok.sum(),'RMS %.2f%% bias %+.2f%% P95 %.1f%% max %.1f%%'%(100*np.sqrt(np.mean(e**2)),100*e.mean(),100*np.percentile(np.abs(e),95),100*np.abs(e).max()))
